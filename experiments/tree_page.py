"""The whole learned tree as one self-contained HTML page (``tree.html`` beside ``tree.png``).

Every node is in the page (its data is one JSON block); the script draws them as SVG
and needs no network (no library, nothing fetched). The page opens folded as
``tree.png`` is; clicking a test node folds or opens its subtree, dragging pans, the
wheel zooms, and the bar above opens the tree to a depth, opens it whole, fits it to
the window or finds a node by id. ``tree.html#all`` opens with every node shown.
docs/foxglove.md ('The tree') has a screenshot.

As on ``tree.png``, a test with a frame shows it (a JPEG thumbnail in the page, at most
:data:`MAX_THUMBNAILS` of them, those of the nodes the page opens with first, so that a
large tree's page stays small), a word's edge its colour swatch and a leaf its action's
arrow and share of the visits. A tree learned on from another model (``train_epuck.py
--from``) outlines in purple the nodes grown since, and its legend counts the leaves kept
and the subtrees pruned and grown (:func:`learner.tree.tree_changes`).
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path

import cv2

from experiments.tree_view import NEW_COLOUR, TreeView, ink

THUMBNAIL_WIDTH = 80
"""The width of a test's frame in the page, in pixels (60 high for the e-puck's 4:3)."""
MAX_THUMBNAILS = 200
"""Frames in one page at most: about 2.7 KB each (a JPEG in base64), 540 KB in all."""


def page_data(view: TreeView, opened: set[int], leaf_labels: dict[int, str] | None = None) -> dict:
    """The page's JSON: every node of ``view`` and the nodes it opens with."""
    leaf_labels = leaf_labels or {}
    shown = view.shown(opened)  # the frames of the nodes shown as the page opens come first
    order = shown + sorted(set(view.nodes) - set(shown), key=view.rank.get)
    framed = [node_id for node_id in order if node_id in view.frames]
    frames = {n: thumbnail_uri(view.frames[n].thumbnail(THUMBNAIL_WIDTH)) for n in framed[:MAX_THUMBNAILS]}
    return {
        "root": view.root,
        "opened": sorted(opened),
        "legend": view.legend(),
        "nodes": [
            {
                "id": node.id,
                "parent": node.parent,
                "depth": node.depth,
                "children": list(node.children),
                "label": node.label,
                "kind": node.kind,
                "edge": node.edge,
                "swatch": node.swatch,
                "ink": node.swatch and ink(node.swatch),
                "visits": node.visits,
                "of_visits": None if node.of_visits is None else round(node.of_visits, 4),
                "leaves": node.n_leaves,
                "action": node.action,
                "arrow": node.arrow,
                "share": round(node.share, 3),
                "note": leaf_labels.get(node.id, ""),
                "frame": frames.get(node.id),
                "new": node.new,
            }
            for node in view.nodes.values()  # level order
        ],
    }


def thumbnail_uri(rgb) -> str:
    """An RGB thumbnail as a ``data:`` URI of a JPEG: a quarter of a PNG's size (2 KB against
    9 KB for the e-puck's 80x60), and a frame is only there to be recognised."""
    ok, encoded = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 85])
    if not ok:
        raise RuntimeError(f"OpenCV could not JPEG-encode a thumbnail of shape {rgb.shape}")
    return "data:image/jpeg;base64," + base64.b64encode(encoded.tobytes()).decode("ascii")


def write_tree_page(
    view: TreeView,
    path: Path,
    opened: set[int],
    title: str = "",
    leaf_labels: dict[int, str] | None = None,
) -> Path:
    """Write the page of ``view`` to ``path``, opening first the ``opened`` nodes."""
    title = title or f"{view.n_leaves} states, average depth {view.average_depth:.2f}"
    data = json.dumps(page_data(view, opened, leaf_labels), separators=(",", ":"))
    page = (
        _PAGE.replace("__TITLE__", html.escape(title))
        .replace("__NEW__", NEW_COLOUR)
        .replace("__DATA__", data.replace("</", "<\\/"))  # no "</script>" inside the block
        .replace("__SCRIPT__", _SCRIPT)
    )
    Path(path).write_text(page, encoding="utf-8")
    return Path(path)


_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>__TITLE__</title>
<style>
  html, body { margin: 0; height: 100%; font: 13px sans-serif; overflow: hidden; }
  #bar { position: fixed; top: 0; left: 0; right: 0; padding: 6px 10px; background: #f4f4f4;
         border-bottom: 1px solid #ccc; z-index: 1; }
  #bar b { margin-right: 12px; }
  #bar input { width: 4em; }
  #hint, #legend { color: #666; margin-left: 12px; }
  svg { position: absolute; top: 0; left: 0; width: 100%; height: 100%; cursor: grab; }
  svg.panning { cursor: grabbing; }
  .node { cursor: pointer; }
  .leaf { cursor: default; }
  text { font-size: 10px; text-anchor: middle; dominant-baseline: middle; pointer-events: none; }
  .edge-label { fill: #1f77b4; }
  .leaf-id { fill: #666; font-size: 8px; text-anchor: start; }
  .arrow { font-size: 16px; }
  .found circle, .found rect { stroke: #d62728; stroke-width: 3; }
  .new > circle, .new > rect { stroke: __NEW__; stroke-width: 3; }
</style>
</head>
<body>
<div id="bar">
  <b>__TITLE__</b>
  <button id="as-png">as tree.png</button>
  <button id="all">open all</button>
  <label>open to depth <input id="depth" type="number" min="0" value="2"></label>
  <button id="fit">fit</button>
  <label>node <input id="find" type="number" min="0"></label>
  <span id="hint"></span>
  <span id="legend"></span>
</div>
<svg id="view"><g id="scene"></g></svg>
<script type="application/json" id="tree-data">__DATA__</script>
<script>
__SCRIPT__
</script>
</body>
</html>
"""

_SCRIPT = r"""
"use strict";
const data = JSON.parse(document.getElementById("tree-data").textContent);
const nodes = new Map(data.nodes.map((n) => [n.id, n]));
const internal = data.nodes.filter((n) => n.children.length).map((n) => n.id);
const SVG = "http://www.w3.org/2000/svg";
const DX = 96, DY = 120;
const svg = document.getElementById("view"), scene = document.getElementById("scene");
let open = new Set(location.hash === "#all" ? internal : data.opened);
let view = { x: 0, y: 0, k: 1 }, found = null;

function make(tag, attributes, parent) {
  const element = document.createElementNS(SVG, tag);
  for (const [key, value] of Object.entries(attributes)) element.setAttribute(key, value);
  if (parent) parent.appendChild(element);
  return element;
}

function lines(parent, text, x, y, extra) {
  const rows = text.split("\n");
  rows.forEach((row, i) => {
    make("text", { x: x, y: y + (i - (rows.length - 1) / 2) * 12, ...(extra || {}) }, parent)
      .textContent = row;
  });
}

function layout() {
  // The bottom row's boxes side by side, a parent above the middle of its children.
  const position = new Map();
  let next = 0;
  const stack = [[data.root, false]];
  while (stack.length) {
    const [id, done] = stack.pop();
    const node = nodes.get(id);
    if (!open.has(id) || !node.children.length) {
      position.set(id, [next++ * DX, node.depth * DY]);
    } else if (done) {
      const xs = node.children.map((c) => position.get(c)[0]);
      position.set(id, [(xs[0] + xs[xs.length - 1]) / 2, node.depth * DY]);
    } else {
      stack.push([id, true]);
      for (let i = node.children.length - 1; i >= 0; i--) stack.push([node.children[i], false]);
    }
  }
  return position;
}

function percent(share) {  // as experiments/tree_view.py's percent
  return share > 0 && share < 0.005 ? "<1%" : Math.round(100 * share) + "%";
}

const FW = 80, FH = 60;  // a test's frame

function edgeLabel(parent, child, x, y) {
  // The edge's value: on its word's colour swatch, else on white.
  const width = 7 * [...child.edge].length + 4;
  make("rect", { x: x - width / 2, y: y - 7, width: width, height: 14, fill: child.swatch || "white",
                 stroke: child.swatch ? "#666" : "none" }, parent);
  const glyph = [...child.edge].length === 1 && !child.swatch;  // an action's arrow: larger
  lines(parent, child.edge, x, y, child.swatch ? { fill: child.ink } : { class: "edge-label" + (glyph ? " arrow" : "") });
}

function frame(g, node, x, y, colour) {
  // The camera image that reached the test, its FOA circled; returns where its text goes.
  make("image", { href: node.frame, x: x - FW / 2, y: y - FH / 2, width: FW, height: FH }, g);
  make("rect", { x: x - FW / 2, y: y - FH / 2, width: FW, height: FH, fill: "none",
                 stroke: colour, "stroke-width": 2 }, g);
  return FH / 2 + 2;
}

function render() {
  const position = layout();
  scene.textContent = "";
  const edges = make("g", {}, scene), boxes = make("g", {}, scene);
  for (const [id, [x, y]] of position) {
    const node = nodes.get(id);
    if (open.has(id)) {
      for (const child of node.children) {
        const [cx, cy] = position.get(child);
        make("line", { x1: x, y1: y, x2: cx, y2: cy, stroke: "#999" }, edges);
        edgeLabel(edges, nodes.get(child), (x + cx) / 2, (y + cy) / 2);
      }
    }
    const leaf = !node.children.length;
    const g = make("g", { class: "node" + (leaf ? " leaf" : "") + (node.new ? " new" : "") +
                          (id === found ? " found" : ""),
                          "data-id": id }, boxes);
    make("title", {}, g).textContent =
      `node ${id}: ${leaf ? "leaf" : node.label.replace(/\n/g, " ")}\n` +
      `${node.visits} visits, ${node.leaves} leaves, best ${node.action} (${percent(node.share)})`;
    const colour = node.kind === "history" ? "#1f77b4" : "#2ca02c";
    if (leaf) {
      make("circle", { cx: x, cy: y, r: 14, fill: "#ff7f0e" }, g);
      lines(g, node.arrow, x, y, [...node.arrow].length === 1 ? { class: "arrow" } : {});
      lines(g, String(id), x + 12, y - 14, { class: "leaf-id" });
      const below = [node.of_visits === null ? "" : percent(node.of_visits) + " of visits", node.note];
      lines(g, below.filter(Boolean).join("\n"), x, y + 30);
    } else if (open.has(id)) {
      if (node.frame) {
        lines(g, node.label.replace(/\n/g, " "), x, y + frame(g, node, x, y, colour) + 6);
      } else {
        make("circle", { cx: x, cy: y, r: 26, fill: colour, "fill-opacity": 0.3 }, g);
        lines(g, node.label, x, y);
      }
    } else {
      const top = node.frame ? frame(g, node, x, y, colour) : -8;
      const text = `${node.label}\n${node.leaves} leaves\n${node.visits} visits\n` +
                   `best ${node.arrow} ${percent(node.share)}`;
      const rows = text.split("\n").length;
      make("rect", { x: x - 44, y: y + top, width: 88, height: 12 * rows + 8, rx: 5,
                     fill: "#ebebeb", stroke: "#888" }, g);
      lines(g, text, x, y + top + 6 + 6 * rows);
    }
    if (!leaf) g.addEventListener("click", () => { if (!dragged) toggle(id); });
  }
  document.getElementById("hint").textContent =
    `${nodes.size} nodes, ${position.size} shown; click a test to fold or open it, ` +
    "drag to pan, wheel to zoom";
  document.getElementById("legend").textContent = data.legend;
  place();
}

function toggle(id) { open.has(id) ? open.delete(id) : open.add(id); render(); }
function place() { scene.setAttribute("transform", `translate(${view.x},${view.y}) scale(${view.k})`); }

function fit() {
  const box = scene.getBBox(), top = 40;
  const width = svg.clientWidth, height = svg.clientHeight - top;
  view.k = Math.min(2, width / (box.width + 40), height / (box.height + 40));
  view.x = (width - box.width * view.k) / 2 - box.x * view.k;
  view.y = top + (height - box.height * view.k) / 2 - box.y * view.k;
  place();
}

let dragged = false, start = null;
svg.addEventListener("pointerdown", (e) => { start = [e.clientX, e.clientY, view.x, view.y]; dragged = false; });
window.addEventListener("pointermove", (e) => {
  if (!start) return;
  const dx = e.clientX - start[0], dy = e.clientY - start[1];
  if (Math.abs(dx) + Math.abs(dy) > 3) { dragged = true; svg.classList.add("panning"); }
  if (dragged) { view.x = start[2] + dx; view.y = start[3] + dy; place(); }
});
window.addEventListener("pointerup", () => { start = null; svg.classList.remove("panning"); });
svg.addEventListener("wheel", (e) => {
  e.preventDefault();
  const factor = Math.exp(-e.deltaY * 0.0015);
  view.x = e.clientX - (e.clientX - view.x) * factor;
  view.y = e.clientY - (e.clientY - view.y) * factor;
  view.k *= factor;
  place();
}, { passive: false });

document.getElementById("as-png").onclick = () => { open = new Set(data.opened); render(); fit(); };
document.getElementById("all").onclick = () => { open = new Set(internal); render(); focus(data.root, 0.6, 0.1); };
document.getElementById("depth").onchange = (e) => {
  const depth = Number(e.target.value);
  open = new Set(internal.filter((id) => nodes.get(id).depth < depth));
  render(); fit();
};
document.getElementById("fit").onclick = fit;
document.getElementById("find").onchange = (e) => {
  const id = Number(e.target.value);
  if (!nodes.has(id)) return;
  for (let p = nodes.get(id).parent; p !== undefined && p !== null; p = nodes.get(p).parent) open.add(p);
  found = id;
  render();
  focus(id, 1.5, 0.5);
};

function focus(id, k, height) {
  // Zoom ``k`` with node ``id`` centred across the window, at ``height`` of its height.
  const [x, y] = layout().get(id);
  view.k = k;
  view.x = svg.clientWidth / 2 - x * k;
  view.y = 40 + (svg.clientHeight - 40) * height - y * k;
  place();
}
render();
if (location.hash === "#all") focus(data.root, 0.6, 0.1); else fit();
"""
