#!/usr/bin/python3
"""Draws motion traces (evo-sim --trace JSON, or `evo --json trace` output) as
SVG filmstrips, one row each.

    scripts/filmstrip.py OUT.svg LABEL=TRACE.json [LABEL=TRACE.json ...]

Each row shows the figure every --every seconds in its own panel; the camera
follows the centre of mass, the ground carries metre ticks, and each panel
states its time and how far the centre of mass has gone. 3D figures are drawn
in an oblique view (x right, z up, y receding to the right) so that limbs
across the direction of travel stay visible and the ground stays a line. Standard library only.
"""
import argparse
import json
import sys
from xml.sax.saxutils import escape

PANEL_W, PANEL_H, SCALE = 150, 150, 110  # px per panel; px per metre
LABEL_W, ROW_GAP = 190, 18


def project(point, dims):
    """World point -> (horizontal, vertical) metres on the page."""
    if dims == 2:
        return point[0], point[1]
    x, y, z = point
    return x + 0.45 * y, z


def load_trace(path):
    """A trace in evo-sim's form, from evo-sim's --trace JSON or the CLI's
    `evo --json trace` ({"header": ..., "motion": MotionTrace}, limbs as
    {"from_node", "to_node"})."""
    with open(path) as f:
        data = json.load(f)
    data = data.get("motion", data)
    return {"dims": int(data["dims"]), "node_count": int(data["node_count"]),
            "limbs": [(int(l.get("from_node", 0)), int(l.get("to_node", 0)))
                      if isinstance(l, dict) else (int(l[0]), int(l[1]))
                      for l in data["limbs"]],
            "frame_rate": float(data["frame_rate"]),
            "times": [float(t) for t in data["times"]],
            "positions": [float(v) for v in data["positions"]]}


def frame_points(trace, f):
    dims, n = trace["dims"], trace["node_count"]
    pos = trace["positions"]
    base = f * (n + 1) * dims
    return [tuple(pos[base + p * dims: base + (p + 1) * dims]) for p in range(n + 1)]


def panel(trace, f, x0, y0, start_x):
    dims = trace["dims"]
    pts = frame_points(trace, f)
    com = project(pts[-1], dims)
    ground_y = y0 + PANEL_H - 22

    def to_px(p):
        h, v = project(p, dims)
        return x0 + PANEL_W / 2 + (h - com[0]) * SCALE, ground_y - v * SCALE

    out = [f'<rect x="{x0}" y="{y0}" width="{PANEL_W}" height="{PANEL_H}" '
           'fill="#fbfbf8" stroke="#ddd"/>',
           f'<clipPath id="c{x0}_{y0}"><rect x="{x0}" y="{y0}" width="{PANEL_W}" '
           f'height="{PANEL_H}"/></clipPath><g clip-path="url(#c{x0}_{y0})">',
           f'<line x1="{x0}" y1="{ground_y}" x2="{x0 + PANEL_W}" y2="{ground_y}" '
           'stroke="#6b5" stroke-width="2"/>']
    # Metre ticks, labelled with their distance from the start.
    first = int(com[0] - PANEL_W / 2 / SCALE) - 1
    for m in range(first, first + int(PANEL_W / SCALE) + 3):
        px = x0 + PANEL_W / 2 + (m - com[0]) * SCALE
        if x0 <= px <= x0 + PANEL_W:
            out.append(f'<line x1="{px:.1f}" y1="{ground_y}" x2="{px:.1f}" '
                       f'y2="{ground_y + 5}" stroke="#585"/>')
            out.append(f'<text x="{px:.1f}" y="{ground_y + 15}" font-size="9" '
                       f'text-anchor="middle" fill="#585">{m - round(start_x)} m</text>')
    for a, b in trace["limbs"]:
        (ax, ay), (bx, by) = to_px(pts[a]), to_px(pts[b])
        out.append(f'<line x1="{ax:.1f}" y1="{ay:.1f}" x2="{bx:.1f}" y2="{by:.1f}" '
                   'stroke="#234" stroke-width="3" stroke-linecap="round"/>')
    hx, hy = to_px(pts[0])
    out.append(f'<circle cx="{hx:.1f}" cy="{hy:.1f}" r="5" fill="#d42"/>')
    cx, cy = to_px(pts[-1])
    out.append(f'<circle cx="{cx:.1f}" cy="{cy:.1f}" r="2.5" fill="#48c"/>')
    out.append("</g>")
    t = trace["times"][f]
    out.append(f'<text x="{x0 + 4}" y="{y0 + 12}" font-size="10" fill="#333">'
               f't = {t:.1f} s, x = {pts[-1][0] - start_x:+.2f} m</text>')
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out")
    parser.add_argument("rows", nargs="+", help="LABEL=TRACE.json")
    parser.add_argument("--every", type=float, default=1.0,
                        help="seconds between panels (default 1)")
    args = parser.parse_args()
    rows = []
    for spec in args.rows:
        label, _, path = spec.partition("=")
        if not path:
            sys.exit(f"filmstrip: {spec!r} is not LABEL=TRACE.json")
        rows.append((label, load_trace(path)))
    panels = 0
    body = []
    for r, (label, trace) in enumerate(rows):
        y0 = 10 + r * (PANEL_H + ROW_GAP)
        step = max(1, round(args.every * trace["frame_rate"]))
        frames = list(range(0, len(trace["times"]), step))
        panels = max(panels, len(frames))
        start_x = frame_points(trace, 0)[-1][0]
        # One line per comma-separated part, so long names fit the column.
        parts = label.split(", ")
        top = y0 + PANEL_H / 2 - 7 * (len(parts) - 1)
        for n, part in enumerate(parts):
            body.append(f'<text x="8" y="{top + 14 * n:.1f}" font-size="12" '
                        f'fill="#222">{escape(part)}</text>')
        for i, f in enumerate(frames):
            body += panel(trace, f, LABEL_W + i * PANEL_W, y0, start_x)
    width = LABEL_W + panels * PANEL_W + 10
    height = 10 + len(rows) * (PANEL_H + ROW_GAP)
    with open(args.out, "w") as f:
        f.write(f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" '
                f'height="{height}" font-family="sans-serif">\n'
                f'<rect width="{width}" height="{height}" fill="white"/>\n')
        f.write("\n".join(body))
        f.write("\n</svg>\n")


if __name__ == "__main__":
    main()
