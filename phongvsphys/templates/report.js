// The report's compare widget, one per scene: any two steps side by side (a split slider; a
// swap button that swaps the two selects, so the captions always say what is shown), the
// CIEDE2000 map of exactly those two steps with its colour bar, a shared zoom / pan in whole
// pixels, a pixel read-out of both images' linear values, and the scene's exposure.
// Plain DOM, no network: images read from file:// would taint a canvas, so the read-out's
// values come from each step's STEP.pixels.js, loaded when the pointer first rests on it.
"use strict";
(function () {
  var ZOOMS = [1, 2, 3, 4, 6, 8, 12, 16];

  function half(h) {  // IEEE 754 binary16 -> number
    var sign = h & 0x8000 ? -1 : 1, e = (h >> 10) & 0x1f, f = h & 0x3ff;
    if (e === 0) { return sign * Math.pow(2, -14) * (f / 1024); }
    if (e === 31) { return f ? NaN : sign * Infinity; }
    return sign * Math.pow(2, e - 15) * (1 + f / 1024);
  }

  var pixelCache = {};
  function pixels(image, key, done) {  // the step's decoded pixels, or null while loading
    var store = window.phongvsphysPixels || {};
    if (pixelCache[key]) { return pixelCache[key]; }
    if (store[key]) {
      var bytes = atob(store[key].rgb), words = new Uint16Array(bytes.length / 2);
      for (var i = 0; i < words.length; i++) { words[i] = bytes.charCodeAt(2 * i) | (bytes.charCodeAt(2 * i + 1) << 8); }
      pixelCache[key] = {width: store[key].width, height: store[key].height, words: words};
      return pixelCache[key];
    }
    if (!document.querySelector('script[data-pixels="' + CSS.escape(key) + '"]')) {
      var script = document.createElement("script");
      script.src = image.pixels;
      script.dataset.pixels = key;
      script.onload = done;
      document.head.appendChild(script);
    }
    return null;
  }

  function fmt(v) { return isFinite(v) ? Number(v.toPrecision(3)).toString() : String(v); }

  function setUp(box) {
    var images = JSON.parse(box.querySelector("script.images").textContent);
    var pairs = JSON.parse(box.querySelector("script.pairs").textContent);
    var q = function (sel) { return box.querySelector(sel); };
    var stepA = q(".step-a"), stepB = q(".step-b"), split = q(".split"), exposure = q(".exposure");
    var under = q("img.under"), over = q("img.over"), delta = q("img.delta");
    var caption = q(".compare-caption"), deltaCaption = q(".delta-caption"), readout = q(".readout");
    var viewports = box.querySelectorAll(".viewport"), zoomLevel = q(".zoom-level");
    var scene = box.dataset.name;  // the scene's folder, as its pixel scripts name it
    var view = {zoom: 0, x: 0, y: 0}, lastPoint = null;

    function png(index) { return images[index].png[exposure.value]; }
    function pairOf(a, b) {
      var lo = Math.min(a, b), hi = Math.max(a, b);
      return pairs.filter(function (p) { return p.a === lo && p.b === hi; })[0];
    }

    function update() {
      var a = Number(stepA.value), b = Number(stepB.value);
      under.src = png(a);
      over.src = png(b);
      over.style.clipPath = "inset(0 0 0 " + split.value + "%)";
      caption.textContent = "left: " + images[a].step + ", right: " + images[b].step +
        " (split at " + split.value + "%, exposure " + (exposure.value > 0 ? "+" : "") + exposure.value + " EV)";
      var pair = a === b ? null : pairOf(a, b);
      if (pair) {
        delta.src = pair.map;
        delta.style.visibility = "visible";
        deltaCaption.textContent = "CIEDE2000 \u0394E00 per pixel between " + images[pair.a].step + " and " +
          images[pair.b].step + " (the later step exposure-matched to the earlier; 1 is just noticeable); mean over the object pixels " +
          (pair.ciede2000 === null ? "undefined (no object pixels)" : pair.ciede2000.toFixed(2)) + ".";
      } else {
        delta.style.visibility = "hidden";
        deltaCaption.textContent = "the same step on both sides: no difference to map";
      }
      (box.closest("section") || box).querySelectorAll("img.fixed, img.strip").forEach(function (img) {
        var entry = images.filter(function (e) { return e.step === img.dataset.step; })[0];
        if (entry) { img.src = entry.png[exposure.value]; }
      });
      showReadout();
    }

    function swap() {
      var a = stepA.value;
      stepA.value = stepB.value;
      stepB.value = a;
      update();
    }

    function applyView() {
      var z = ZOOMS[view.zoom];
      viewports.forEach(function (vp) {
        var w = vp.clientWidth, h = vp.clientHeight;  // keep the picture covering the viewport
        view.x = Math.min(0, Math.max(w - w * z, view.x));
        view.y = Math.min(0, Math.max(h - h * z, view.y));
      });
      viewports.forEach(function (vp) {
        vp.firstElementChild.style.transform = "translate(" + view.x + "px, " + view.y + "px) scale(" + z + ")";
      });
      zoomLevel.textContent = z + "\u00d7";
    }

    function zoomTo(level, cx, cy) {  // keep the point (cx, cy) of the viewport where it is
      level = Math.max(0, Math.min(ZOOMS.length - 1, level));
      var vp = viewports[0], before = ZOOMS[view.zoom], after = ZOOMS[level];
      if (cx === undefined) { cx = vp.clientWidth / 2; cy = vp.clientHeight / 2; }
      view.x = cx - (cx - view.x) * after / before;
      view.y = cy - (cy - view.y) * after / before;
      view.zoom = level;
      applyView();
    }

    function pixelAt(vp, clientX, clientY) {  // the film pixel under a point, or null
      var rect = vp.getBoundingClientRect(), z = ZOOMS[view.zoom];
      var width = Number(vp.dataset.width), height = Number(vp.dataset.height);
      var px = Math.floor((clientX - rect.left - vp.clientLeft - view.x) / z * width / vp.clientWidth);
      var py = Math.floor((clientY - rect.top - vp.clientTop - view.y) / z * height / vp.clientHeight);
      return px >= 0 && py >= 0 && px < width && py < height ? {x: px, y: py} : null;
    }

    function showReadout() {
      if (!lastPoint) { return; }
      var parts = [], p = lastPoint;
      [["left", Number(stepA.value)], ["right", Number(stepB.value)]].forEach(function (side) {
        var image = images[side[1]], key = scene + "/" + image.step;
        var data = pixels(image, key, showReadout);
        if (!data) { parts.push(side[0] + " " + image.step + ": loading"); return; }
        var i = 3 * (p.y * data.width + p.x);
        parts.push(side[0] + " " + image.step + ": RGB " + [0, 1, 2].map(function (c) {
          return fmt(half(data.words[i + c]));
        }).join(" "));
      });
      readout.textContent = "pixel (" + p.x + ", " + p.y + "), linear radiance as in the EXR: " + parts.join("; ");
    }

    viewports.forEach(function (vp) {
      var drag = null;
      vp.addEventListener("pointermove", function (event) {
        if (drag) {
          view.x = drag.x + event.clientX - drag.cx;
          view.y = drag.y + event.clientY - drag.cy;
          applyView();
        }
        var p = pixelAt(vp, event.clientX, event.clientY);
        if (p) { lastPoint = p; showReadout(); }
      });
      vp.addEventListener("pointerdown", function (event) {
        drag = {x: view.x, y: view.y, cx: event.clientX, cy: event.clientY};
        if (vp.setPointerCapture) { vp.setPointerCapture(event.pointerId); }
        event.preventDefault();  // no image drag-and-drop; keep the keys here
        vp.focus();
      });
      vp.addEventListener("pointerup", function () { drag = null; });
      vp.addEventListener("wheel", function (event) {
        var rect = vp.getBoundingClientRect();
        zoomTo(view.zoom + (event.deltaY < 0 ? 1 : -1), event.clientX - rect.left, event.clientY - rect.top);
        event.preventDefault();
      }, {passive: false});
      vp.addEventListener("keydown", function (event) {
        var keys = {"+": function () { zoomTo(view.zoom + 1); }, "=": function () { zoomTo(view.zoom + 1); },
                    "-": function () { zoomTo(view.zoom - 1); }, "0": function () { view.x = view.y = 0; zoomTo(0); },
                    "s": swap, "ArrowLeft": function () { view.x += 16; applyView(); },
                    "ArrowRight": function () { view.x -= 16; applyView(); },
                    "ArrowUp": function () { view.y += 16; applyView(); },
                    "ArrowDown": function () { view.y -= 16; applyView(); }};
        if (keys[event.key]) { keys[event.key](); event.preventDefault(); }
      });
    });

    [stepA, stepB, exposure].forEach(function (el) { el.addEventListener("change", update); });
    split.addEventListener("input", update);
    q(".swap").addEventListener("click", swap);
    // The filmstrip above the widget (the section's): a frame compares its step with the one before it.
    var section = box.closest("section") || document;
    section.querySelectorAll(".filmstrip .frame").forEach(function (frame) {
      frame.addEventListener("click", function () {
        var index = Number(frame.dataset.index);
        stepA.value = String(Math.max(0, index - 1));
        stepB.value = String(index);
        update();
        box.scrollIntoView({block: "nearest"});
      });
    });
    q(".zoom-in").addEventListener("click", function () { zoomTo(view.zoom + 1); });
    q(".zoom-out").addEventListener("click", function () { zoomTo(view.zoom - 1); });
    q(".zoom-reset").addEventListener("click", function () { view.x = view.y = 0; zoomTo(0); });
    update();
    applyView();
  }
  document.querySelectorAll(".compare").forEach(setUp);
})();
