"""What the scene's page does when WebGL is rendered in software (SwiftShader, llvmpipe: a
machine without a usable GPU, a virtual machine, a remote desktop, the headless test browser).

In SwiftShader a frame of this scene cost ~0.8 core-seconds at 1400 × 900 with the WebGL
canvas's default 4× multisampling and ~0.4 without it (measured 2026-12-20, ``bench/
scene_bench.py --variants``), and viser's client draws at least one frame a second, more
while anything changes: every click waited for the frame in flight. :data:`PAGE_SCRIPT` runs
first in the page (:func:`app.scene.viser_private.page_head_script`): it asks a throw-away
WebGL context for the renderer's name (``WEBGL_debug_renderer_info``) and, for a software
one, makes the page's WebGL contexts without multisampling. A GPU's page is left as it is.

The page keeps what it found in ``window.motionTransferWebGL`` (``renderer``, ``software``)
for the benchmark and the tests.
"""

from __future__ import annotations

__all__ = ["PAGE_SCRIPT", "SOFTWARE_RENDERERS"]

# Substrings of UNMASKED_RENDERER_WEBGL that name a CPU rasteriser.
SOFTWARE_RENDERERS = ("SwiftShader", "llvmpipe", "softpipe", "Software", "Microsoft Basic Render")

PAGE_SCRIPT = """(() => {
  const software = %s;
  let renderer = "unknown";
  try {
    const probe = document.createElement("canvas").getContext("webgl");
    const info = probe && probe.getExtension("WEBGL_debug_renderer_info");
    if (info) renderer = String(probe.getParameter(info.UNMASKED_RENDERER_WEBGL));
    const lose = probe && probe.getExtension("WEBGL_lose_context");
    if (lose) lose.loseContext();
  } catch (e) {}
  const isSoftware = software.some((name) => renderer.includes(name));
  window.motionTransferWebGL = { renderer: renderer, software: isSoftware };
  if (!isSoftware) return;
  const getContext = HTMLCanvasElement.prototype.getContext;
  HTMLCanvasElement.prototype.getContext = function (type, attributes) {
    if (type === "webgl2" || type === "webgl") {
      attributes = Object.assign({}, attributes, { antialias: false });
    }
    return getContext.call(this, type, attributes);
  };
})();""" % ("[" + ", ".join(f'"{name}"' for name in SOFTWARE_RENDERERS) + "]")
