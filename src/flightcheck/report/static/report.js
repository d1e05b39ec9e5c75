/* flightcheck report: draws the page's figures (plotly.js) from its inline data, one after the
   other so the page paints first, and points the plots at a row's place and time on a click. */
(function () {
  "use strict";
  var data = JSON.parse(document.getElementById("fc-data").textContent);
  // arrays several traces share are stored once: put them back where they are named
  Object.keys(data.figures).forEach(function (name) {
    data.figures[name].data.forEach(function (trace) {
      ["x", "y", "customdata"].forEach(function (key) {
        var v = trace[key];
        if (v && typeof v === "object" && v.ref !== undefined) { trace[key] = data.arrays[v.ref]; }
      });
    });
  });
  var nodes = Array.prototype.slice.call(document.querySelectorAll("[data-figure]"));
  var state = { expected: nodes.length, rendered: 0, errors: [], done: null };
  window.flightcheckReport = state;
  var config = {
    displaylogo: false,
    responsive: true,
    modeBarButtonsToRemove: ["lasso2d", "select2d", "sendDataToCloud"]
  };
  var FOCUS_S = 60; // a focused time is shown ± this many seconds
  var MARK = "#ff00ff";

  function figure(name) {
    return document.querySelector('[data-figure="' + name + '"]');
  }

  function finish() {
    state.done = performance.now();
    document.documentElement.setAttribute("data-plots", state.errors.length ? "errors" : "rendered");
    var row = location.hash.slice(1);
    data.marks.forEach(function (m) { if (m.row === row) { focus(m); } });
  }

  function renderNext(i) {
    if (i >= nodes.length) { finish(); return; }
    var node = nodes[i];
    var spec = data.figures[node.getAttribute("data-figure")];
    if (!spec) {
      state.errors.push("no figure " + node.getAttribute("data-figure"));
      renderNext(i + 1);
      return;
    }
    // the div keeps the figure's height: a relayout re-measures the div (autosize), and an
    // emptied div would measure its CSS minimum
    if (spec.layout.height) { node.style.height = spec.layout.height + "px"; }
    Plotly.newPlot(node, spec.data, spec.layout, config).then(function () {
      state.rendered += 1;
      node.setAttribute("data-rendered", "yes");
      setTimeout(function () { renderNext(i + 1); }, 0);
    }, function (err) {
      state.errors.push(String(err));
      renderNext(i + 1);
    });
  }

  function rendered(node) {
    return node && node.getAttribute("data-rendered") === "yes";
  }

  function focus(mark) {
    var map = figure("map");
    var target = null;
    if (rendered(map) && mark.e !== null && mark.n !== null) {
      var full = data.figures.map.layout.xaxis.range;
      var r = Math.max((full[1] - full[0]) * 0.06, 300);
      Plotly.relayout(map, {
        "xaxis.range": [mark.e - r, mark.e + r],
        "yaxis.range": [mark.n - r, mark.n + r],
        shapes: [{ type: "circle", xref: "x", yref: "y", x0: mark.e - r / 5, x1: mark.e + r / 5,
                   y0: mark.n - r / 5, y1: mark.n + r / 5, line: { color: MARK, width: 2 } }]
      });
      target = map;
    }
    if (mark.t !== null) {
      var plot = figure(mark.vehicle ? "vehicle-" + mark.vehicle : "separation");
      if (rendered(plot)) {
        Plotly.relayout(plot, {
          "xaxis.range": [mark.t - FOCUS_S, mark.t + FOCUS_S],
          shapes: [{ type: "line", xref: "x", yref: "paper", x0: mark.t, x1: mark.t, y0: 0, y1: 1,
                     line: { color: MARK, width: 1.5 } }]
        });
        target = target || plot;
      }
    }
    Array.prototype.forEach.call(document.querySelectorAll(".focused"), function (el) {
      el.classList.remove("focused");
    });
    var row = document.getElementById(mark.row);
    if (row) { row.classList.add("focused"); }
    var label = document.getElementById("focus-label");
    if (label) { label.textContent = mark.label; }
    if (target) { target.scrollIntoView({ block: "start" }); }
  }

  document.addEventListener("click", function (ev) {
    var a = ev.target.closest ? ev.target.closest("a.focus") : null;
    if (!a) { return; }
    ev.preventDefault();
    var mark = data.marks[Number(a.getAttribute("data-mark"))];
    if (mark) {
      if (mark.row.indexOf("check-") === 0) { history.replaceState(null, "", "#" + mark.row); }
      focus(mark);
    }
  });
  var debug = document.getElementById("show-debug");
  if (debug) {
    debug.addEventListener("change", function () {
      document.body.classList.toggle("show-debug", debug.checked);
    });
  }
  window.flightcheckFocus = function (i) { focus(data.marks[i]); };
  requestAnimationFrame(function () { setTimeout(function () { renderNext(0); }, 0); });
})();
