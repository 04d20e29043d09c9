<?xml version="1.0" encoding="utf-8"?>
<scene version="0.3.0">
    <bsdf type="lambertian" id="white">
        <spectrum name="reflectance" value="0.7 0.7 0.7"/>
    </bsdf>
    <bsdf type="phong" id="glossy">
        <spectrum name="diffuseReflectance" value="0.4 0.1 0.1"/>
        <spectrum name="specularReflectance" value="0.2"/>
        <float name="exponent" value="40"/>
    </bsdf>
</scene>
