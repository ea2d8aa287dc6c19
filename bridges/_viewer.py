"""An interactive 3D view of bridges that works offline: HTML, inline data, a small canvas
script of its own (no library, no CDN), so that it survives nbconvert into a report and a
copy of that file on a machine without network."""

from __future__ import annotations

import hashlib
import html
import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bridges._clusters import Bridge, BridgeSet
from bridges._io import atomic_write
from bridges._packing import Packing
from bridges.plot import ROLE_COLOURS
from bridges.views import unwrapped

# Drawn with the 2-D canvas API rather than WebGL: it runs wherever a browser does, also
# headless and without a GPU. Spheres in orthographic projection are exact circles, painted
# far to near, each shaded by a radial gradient.
_SCRIPT = r"""
(function () {
  var root = document.getElementById(__VIEWER_ID__);
  var data = JSON.parse(root.querySelector("script[type='application/json']").textContent);
  var canvas = root.querySelector("canvas"), ctx = canvas.getContext("2d");
  var select = root.querySelector("select"), info = root.querySelector(".info");
  var backboneBox = root.querySelector("input"), buttons = root.querySelectorAll("button");
  var yaw = 0.6, pitch = 0.35, zoom = 1.0, current = data.selected, drawn = [];
  data.bridges.forEach(function (b, k) {
    var option = document.createElement("option");
    option.value = k; option.textContent = (k + 1) + ": " + b.label;
    select.appendChild(option);
  });
  function project(p, centre) {
    var x = p[0] - centre[0], y = p[1] - centre[1], z = p[2] - centre[2];
    var cy = Math.cos(yaw), sy = Math.sin(yaw), cp = Math.cos(pitch), sp = Math.sin(pitch);
    var x1 = cy * x - sy * y, y1 = sy * x + cy * y;
    return [x1, y1 * sp + z * cp, y1 * cp - z * sp];   // right, up, depth (far > 0)
  }
  function shade(hex, factor) {
    var n = parseInt(hex.slice(1), 16), c = [n >> 16, (n >> 8) & 255, n & 255];
    return "rgb(" + c.map(function (v) {
      return Math.round(factor > 1 ? v + (255 - v) * (factor - 1) : v * factor);
    }).join(",") + ")";
  }
  function draw() {
    var b = data.bridges[current], w = canvas.width, h = canvas.height;
    var backbone = backboneBox.checked, grains = [], extent = 0;
    var all = b.members.concat(b.base), centre = [0, 1, 2].map(function (i) {
      return all.reduce(function (s, g) { return s + g[i]; }, 0) / all.length;
    });
    all.forEach(function (g) {
      extent = Math.max(extent, Math.hypot(g[0] - centre[0], g[1] - centre[1],
                                           g[2] - centre[2]) + g[3]);
    });
    var scale = zoom * 0.45 * Math.min(w, h) / extent;
    function screen(g) {
      var q = project(g, centre);
      return [w / 2 + scale * q[0], h / 2 - scale * q[1], q[2]];
    }
    b.members.forEach(function (g, k) {
      grains.push({g: g, s: screen(g), role: "member", k: k});
    });
    b.base.forEach(function (g, k) { grains.push({g: g, s: screen(g), role: "base", k: k}); });
    grains.sort(function (p, q) { return q.s[2] - p.s[2]; });
    ctx.fillStyle = "#ffffff"; ctx.fillRect(0, 0, w, h);
    drawn = [];
    grains.forEach(function (item) {
      var r = scale * item.g[3] * (backbone ? 0.3 : 1), x = item.s[0], y = item.s[1];
      var colour = data.colours[item.role];
      var gradient = ctx.createRadialGradient(x - 0.35 * r, y - 0.35 * r, 0.1 * r, x, y, r);
      gradient.addColorStop(0, shade(colour, 1.55));
      gradient.addColorStop(0.45, colour);
      gradient.addColorStop(1, shade(colour, 0.55));
      ctx.globalAlpha = item.role === "member" ? 1.0 : (backbone ? 0.6 : 0.35);
      ctx.beginPath(); ctx.arc(x, y, r, 0, 2 * Math.PI); ctx.fillStyle = gradient; ctx.fill();
      drawn.push({x: x, y: y, r: r, item: item});
    });
    ctx.globalAlpha = 1.0;
    ctx.strokeStyle = data.colours.backbone; ctx.lineCap = "round";
    ctx.lineWidth = backbone ? 6 : 3;
    b.backbone.forEach(function (e) {
      var p = screen(b.members[e[0]]), q = screen(b.members[e[1]]);
      ctx.beginPath(); ctx.moveTo(p[0], p[1]); ctx.lineTo(q[0], q[1]); ctx.stroke();
    });
    var legend = [["member", "members (" + b.members.length + ")"],
                  ["base", "base (" + b.base.length + ")"],
                  ["backbone", "backbone (" + b.backbone.length + " bonds)"]];
    ctx.font = "13px sans-serif";
    legend.forEach(function (entry, k) {
      ctx.fillStyle = data.colours[entry[0]];
      ctx.fillRect(10, 10 + 20 * k, 14, 14);
      ctx.fillStyle = "#222"; ctx.fillText(entry[1], 30, 22 + 20 * k);
    });
    select.value = current;
    info.textContent = b.description;
  }
  var dragging = null;
  canvas.addEventListener("pointerdown", function (e) {
    dragging = [e.clientX, e.clientY, e.clientX, e.clientY];
  });
  window.addEventListener("pointerup", function (e) {
    if (dragging && Math.hypot(e.clientX - dragging[2], e.clientY - dragging[3]) < 3) {
      pick(e);
    }
    dragging = null;
  });
  canvas.addEventListener("pointermove", function (e) {
    if (!dragging) return;
    yaw += 0.01 * (e.clientX - dragging[0]);
    pitch = Math.max(-1.5, Math.min(1.5, pitch + 0.01 * (e.clientY - dragging[1])));
    dragging[0] = e.clientX; dragging[1] = e.clientY;
    draw();
  });
  canvas.addEventListener("wheel", function (e) {
    e.preventDefault();
    zoom = Math.max(0.2, Math.min(8, zoom * Math.exp(-0.0015 * e.deltaY)));
    draw();
  }, {passive: false});
  function pick(e) {
    var box = canvas.getBoundingClientRect();
    var x = (e.clientX - box.left) * canvas.width / box.width;
    var y = (e.clientY - box.top) * canvas.height / box.height;
    for (var k = drawn.length - 1; k >= 0; k--) {   // nearest first
      var d = drawn[k];
      if (Math.hypot(x - d.x, y - d.y) <= d.r) {
        var b = data.bridges[current], g = d.item.g;
        var grain = (d.item.role === "member" ? b.member_ids : b.base_ids)[d.item.k];
        info.textContent = b.description + " | picked " + d.item.role + " grain " + grain +
          " at (" + g.slice(0, 3).map(function (v) { return v.toFixed(2); }).join(", ") + ")";
        return;
      }
    }
  }
  select.addEventListener("change", function () { current = +select.value; draw(); });
  backboneBox.addEventListener("change", draw);
  buttons[0].addEventListener("click", function () {
    current = (current + data.bridges.length - 1) % data.bridges.length; draw();
  });
  buttons[1].addEventListener("click", function () {
    current = (current + 1) % data.bridges.length; draw();
  });
  draw();
})();
"""


def _description(bridge: Bridge, unit: str) -> str:
    theta = "n/a" if not math.isfinite(bridge.theta) else f"{math.degrees(bridge.theta):.1f}°"
    return (f"{bridge.kind} bridge, n = {bridge.size}, {bridge.n_base} base particles, "
            f"{len(bridge.backbone)} backbone bonds, Θ = {theta}, "
            f"b = {bridge.base_extension:.2f} {unit}")


def _grains(centres: np.ndarray, radii: np.ndarray) -> list[list[float]]:
    return [[round(float(v), 5) for v in (*centre, radius)]
            for centre, radius in zip(centres, radii, strict=True)]


@dataclass(frozen=True)
class BridgeViewer:
    """An interactive view of bridges (see :func:`bridge_viewer`).

    Shown inline by Jupyter (``_repr_html_``), and kept by nbconvert in the HTML report.

    Attributes
    ----------
    html : str
        The HTML fragment: the controls, a canvas, the data (JSON) and the script.
    bridges : int
        Bridges it holds.
    """

    html: str
    bridges: int

    def _repr_html_(self) -> str:
        return self.html

    def page(self, title: str = "bridges: 3D view") -> str:
        """A whole HTML document holding the view."""
        return (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
                f"<title>{html.escape(title)}</title></head><body>{self.html}</body></html>")

    def save(self, path: str | os.PathLike, title: str = "bridges: 3D view") -> Path:
        """Write :meth:`page` to ``path`` atomically and return the path."""
        path = Path(path)
        with atomic_write(path, "w") as handle:
            handle.write(self.page(title))
        return path


def bridge_viewer(packing: Packing, bridges, *, selected: int | Bridge = 0, width: int = 640,
                  height: int = 480, max_bridges: int = 200, unit: str = "d",
                  order: str = "size") -> BridgeViewer:
    """An interactive 3D view of bridges: rotate (drag), zoom (wheel), pick a bridge (list,
    previous/next) or a grain (click); members, base particles and backbone coloured as in
    :func:`bridges.plot.bridge_3d` (:data:`bridges.plot.ROLE_COLOURS`).

    Self-contained: the coordinates are inlined and drawn by a short script of its own on a
    canvas, so the view works offline, in a notebook, in its nbconvert HTML report and in a
    file written by :meth:`BridgeViewer.save`. A "backbone" box shrinks the grains so that the
    mutual-stabilisation bonds show (the paper's backbone panels).

    Parameters
    ----------
    packing : Packing
    bridges : BridgeSet or sequence of Bridge
        Bridges of ``packing``; coordinates are unwrapped across the periodic box
        (:func:`bridges.views.unwrapped`).
    selected : int or Bridge
        The bridge shown first: an index into ``bridges`` or one of them.
    width, height : int
        Canvas size in pixels.
    max_bridges : int
        At most this many bridges are kept (the selected one, then as ``order`` says), so
        that a packing with thousands of bridges gives a file of reasonable size.
    unit : str
        Length unit shown.
    order : {"size", "given"}
        The list after the selected bridge: the largest first (default), or the order of
        ``bridges``.

    Returns
    -------
    BridgeViewer

    Raises
    ------
    TypeError
        ``packing`` is not a Packing, ``bridges`` not bridges.
    ValueError
        No bridges, ``selected`` not among them, bad sizes.

    Examples
    --------
    >>> import bridges as br
    >>> from bridges.interactive import bridge_viewer
    >>> p = br.datasets.jittered_fcc((3, 3, 3), 0.05, seed=1)
    >>> view = bridge_viewer(p, br.find_bridges(p, tol=0.02))
    >>> view.bridges, "<canvas" in view.html, "http" in view.html
    (11, True, False)
    """
    if not isinstance(packing, Packing):
        raise TypeError(f"packing must be a Packing, got {type(packing).__name__}")
    if isinstance(bridges, BridgeSet):
        bridges = list(bridges)
    if not isinstance(bridges, Sequence) or not all(isinstance(b, Bridge) for b in bridges):
        raise TypeError("bridges must be a BridgeSet or a sequence of Bridge")
    if not bridges:
        raise ValueError("no bridges to show")
    for name, value in (("width", width), ("height", height), ("max_bridges", max_bridges)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
            raise ValueError(f"{name} must be a positive integer, got {value!r}")
    if order not in ("size", "given"):
        raise ValueError(f"order must be 'size' or 'given', got {order!r}")
    if isinstance(selected, Bridge):
        matches = [k for k, b in enumerate(bridges)
                   if b is selected or np.array_equal(b.members, selected.members)]
        if not matches:
            raise ValueError("selected is not one of the bridges")
        first = matches[0]
    elif isinstance(selected, int | np.integer) and not isinstance(selected, bool) \
            and 0 <= selected < len(bridges):
        first = int(selected)
    else:
        raise ValueError(f"selected must be a bridge or an index below {len(bridges)}, got "
                         f"{selected!r}")
    # the selected bridge first, then the largest (stable: ties keep the set's order)
    others = [k for k in range(len(bridges)) if k != first]
    if order == "size":
        others.sort(key=lambda k: -bridges[k].size)
    kept = [first, *others][:max_bridges]
    entries = []
    for k in kept:
        bridge = bridges[k]
        coordinates = unwrapped(packing, bridge)
        entries.append({
            "label": f"{bridge.kind}, n = {bridge.size}",
            "description": _description(bridge, unit),
            "members": _grains(coordinates.members, packing.radii[bridge.members]),
            "base": _grains(coordinates.base, packing.radii[bridge.base]),
            "backbone": coordinates.backbone.tolist(),
            "member_ids": [int(g) for g in bridge.members],
            "base_ids": [int(g) for g in bridge.base]})
    data = json.dumps({"bridges": entries, "selected": 0,
                       "colours": {role: ROLE_COLOURS[role]
                                   for role in ("member", "base", "backbone")}},
                      separators=(",", ":"))
    # "</" would end the inline script element early
    data = data.replace("</", "<\\/")
    identifier = "bridges-viewer-" + hashlib.sha1(data.encode()).hexdigest()[:12]
    shown = (f"{len(kept)} of {len(bridges)} bridges"
             f"{' (the largest)' if order == 'size' else ''}" if len(kept) < len(bridges)
             else f"{len(bridges)} bridges")
    fragment = f"""<div id="{identifier}" class="bridges-viewer" style="font-family:sans-serif">
<div style="margin-bottom:4px">
<button type="button">&#9664;</button> <select></select> <button type="button">&#9654;</button>
<label><input type="checkbox"> backbone</label>
<span style="color:#666;font-size:0.9em"> {shown}; drag to rotate, wheel to zoom, click a grain
to identify it</span></div>
<canvas width="{width}" height="{height}" style="border:1px solid #ccc;touch-action:none">
</canvas>
<div class="info" style="font-size:0.9em"></div>
<script type="application/json">{data}</script>
<script>{_SCRIPT.replace("__VIEWER_ID__", json.dumps(identifier))}</script>
</div>"""
    return BridgeViewer(fragment, len(kept))
