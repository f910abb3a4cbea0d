// Make the vendored widget manager (embed-amd.js) load its fonts from this folder, not
// from a CDN or a path relative to the page: its CSS resolves them against its AMD
// module ids "@jupyter-widgets/html-manager/dist/...", which we map to this folder (the fonts
// lie here too).
(function () {
  var here = document.currentScript.src.replace(/[^/]*$/, "");
  window.__jupyter_widgets_assets_path__ = here;
  if (window.requirejs) {
    window.requirejs.config({ paths: { "@jupyter-widgets": here.replace(/\/$/, "") } });
  }
})();
