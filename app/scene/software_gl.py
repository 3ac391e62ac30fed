"""What the scene's page does when WebGL is rendered in software (SwiftShader, llvmpipe: a
machine without a usable GPU, a virtual machine, a remote desktop, the headless test browser).

In SwiftShader a frame of this scene cost ~0.8 core-seconds at 1400 × 900 with the WebGL
canvas's default 4× multisampling and ~0.4 without it (measured 2026-12-20, ``bench/
scene_bench.py --variants``), and viser's client draws at least one frame a second, more
while anything changes: every click waited for the frame in flight. :data:`PAGE_SCRIPT` runs
first in the page (:func:`app.scene.viser_private.serve_hooks`): it asks a throw-away
WebGL context for the renderer's name (``WEBGL_debug_renderer_info``) and, for a software
one, makes the page's WebGL contexts without multisampling and fixes the canvas's pixel
ratio at :data:`SOFTWARE_DPR` × the screen's (``?fixedDpr=``, viser's own setting; one the
address gives is kept). Without it viser's adaptive pixel ratio, finding a software renderer
slow after 2.5 s of frames (the map filling in, a replay), steps the ratio down twice, and
each step resizes the WebGL canvas: 0.2–1.4 s of the page's main thread in SwiftShader
(measured 2026-12-20 as three.js's ``setSize``), during which no click shows. The ratio it
would settle at is the one fixed here. A GPU's page is left as it is.

The page keeps what it found in ``window.motionTransferWebGL`` (``renderer``, ``software``,
``fixedDpr``) for the benchmark and the tests.
"""

from __future__ import annotations

import json

__all__ = ["PAGE_SCRIPT", "SOFTWARE_DPR", "SOFTWARE_RENDERERS"]

# The lowest pixel ratio viser's adaptive one goes to (its AdaptiveDprMonitor: 0.75 × the
# screen's), where it goes on a software renderer after a few seconds of frames.
SOFTWARE_DPR = 0.75

# Substrings of UNMASKED_RENDERER_WEBGL that name a CPU rasteriser.
SOFTWARE_RENDERERS = ("SwiftShader", "llvmpipe", "softpipe", "Software", "Microsoft Basic Render")

_SCRIPT = """(() => {
  const software = SOFTWARE_NAMES;
  let renderer = "unknown";
  try {
    const probe = document.createElement("canvas").getContext("webgl");
    const info = probe && probe.getExtension("WEBGL_debug_renderer_info");
    if (info) renderer = String(probe.getParameter(info.UNMASKED_RENDERER_WEBGL));
    const lose = probe && probe.getExtension("WEBGL_lose_context");
    if (lose) lose.loseContext();
  } catch (e) {}
  const isSoftware = software.some((name) => renderer.includes(name));
  window.motionTransferWebGL = { renderer: renderer, software: isSoftware, fixedDpr: null };
  if (!isSoftware) return;
  const params = new URLSearchParams(window.location.search);
  if (!params.get("fixedDpr")) {
    params.set("fixedDpr", String(SOFTWARE_DPR * (window.devicePixelRatio || 1)));
    const url = window.location.pathname + "?" + params.toString() + window.location.hash;
    history.replaceState(history.state, "", url);
  }
  window.motionTransferWebGL.fixedDpr = parseFloat(params.get("fixedDpr"));
  const getContext = HTMLCanvasElement.prototype.getContext;
  HTMLCanvasElement.prototype.getContext = function (type, attributes) {
    if (type === "webgl2" || type === "webgl") {
      attributes = Object.assign({}, attributes, { antialias: false });
    }
    return getContext.call(this, type, attributes);
  };
})();"""
PAGE_SCRIPT = _SCRIPT.replace("SOFTWARE_NAMES", json.dumps(list(SOFTWARE_RENDERERS))).replace(
    "SOFTWARE_DPR", repr(SOFTWARE_DPR)
)
