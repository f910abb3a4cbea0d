// Make the vendored widget manager (embed-amd.js) load its fonts from this folder, not
// from a CDN or a path relative to the page. Its bundles resolve the fonts against the
// AMD ids of their modules, "@jupyter-widgets/<name>" or
// "@jupyter-widgets/html-manager/dist/<name>" (whichever loads first), or against
// __jupyter_widgets_assets_path__: all three are mapped to this folder.
(function () {
  var here = document.currentScript.src.replace(/[^/]*$/, "");
  var dir = here.replace(/\/$/, "");
  window.__jupyter_widgets_assets_path__ = here;
  if (window.requirejs) {
    window.requirejs.config({ paths: { "@jupyter-widgets": dir, "@jupyter-widgets/html-manager/dist": dir } });
  }
})();
