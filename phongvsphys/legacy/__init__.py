"""Legacy Phong in: Wavefront OBJ/MTL files (:mod:`.obj_mtl`, :mod:`.obj_import`) and scenes
written by Mitsuba 0.3-0.6 and its exporters (:mod:`.upgrade`, :mod:`.upgrade_0x`).

Nothing is imported here, so that reading one part does not pull in the others.
"""
