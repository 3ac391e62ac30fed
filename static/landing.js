// Landing page: show the server's version and whether the 3D scene is running.
// The iframe and the links go through /scene, which redirects to the viser server.
(function () {
  "use strict";
  const status = document.getElementById("status");
  const version = document.getElementById("version");

  fetch("/api/health")
    .then((r) => (r.ok ? r.json() : Promise.reject(new Error(r.status))))
    .then((h) => {
      version.textContent = "motion-transfer " + h.version;
    })
    .catch(() => {
      version.textContent = "motion-transfer (API not reachable)";
    });

  // A redirect means the scene is running; 404 means this server runs without it.
  fetch("/scene", { redirect: "manual" })
    .then((r) => {
      if (r.type === "opaqueredirect" || (r.status >= 300 && r.status < 400)) {
        status.textContent = "running — drag, shape, plan, replay";
      } else {
        status.textContent = "not running on this server";
        status.classList.add("down");
        document.getElementById("scene-frame").hidden = true;
        document.getElementById("scene-hint").textContent =
          "Start the server with the scene enabled (the default of `motion-transfer serve`).";
      }
    })
    .catch(() => {
      status.textContent = "not reachable";
      status.classList.add("down");
    });
})();
