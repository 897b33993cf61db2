#!/usr/bin/python3
"""Draws how closely figures' heads follow a drawn path (FOLLOW_PATH), as SVG.

    scripts/pathplot.py OUT.svg PATH.txt TITLE LABEL=TRACE.json [LABEL=TRACE.json ...]

PATH.txt is a --fitness-path file (lines of x y, or x y z in 3D, in standing
heights; optionally a time first). Each TRACE.json is a motion trace: evo-sim's
--trace output or the "motion" of `evo --json trace`. Each row places the path
as evaluation does (docs/model.md 5.8): scaled by the figure's standing height
(its highest node at t = 0), starting where node 0 starts, its heights above
the ground. It then draws the path (dashed red) and node 0's trajectory (blue),
with the figure in grey every second. 2D rows are side views. 3D rows are a
view from above (x right, y up the page) beside the head's height over time
against the path's. Standard library only.
"""
import math
import os
import sys
from xml.sax.saxutils import escape

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from filmstrip import load_trace  # noqa: E402

ROW_H, LABEL_W, PLOT_W, GAP = 210, 200, 620, 16
PROFILE_W = 300  # 3D rows: the height profile panel


def read_path(file, dims):
    rows = []
    for line in open(file):
        line = line.split("#", 1)[0].replace(",", " ").split()
        if line:
            rows.append([float(v) for v in line])
    timed = len(rows[0]) == dims + 1
    points = [r[1:] if timed else r for r in rows]
    times = [r[0] for r in rows] if timed else None
    return points, times


def fractions(points, times):
    """Each point's fraction of the run, as CompiledPath computes it."""
    if times:
        span = times[-1] - times[0]
        return [(t - times[0]) / span for t in times]
    s = [0.0]
    for a, b in zip(points, points[1:]):
        s.append(s[-1] + math.dist(a, b))
    return [v / s[-1] if s[-1] > 0 else i / (len(points) - 1) for i, v in enumerate(s)]


def point_at(points, u_list, u):
    for a in range(len(points) - 1):
        if u_list[a + 1] >= u or a == len(points) - 2:
            span = u_list[a + 1] - u_list[a]
            f = min(1.0, max(0.0, (u - u_list[a]) / span)) if span > 0 else 0.0
            return [pa + f * (pb - pa) for pa, pb in zip(points[a], points[a + 1])]
    return points[-1]


def trace_of(file):
    """dims, every frame's points, limbs and times of a trace (filmstrip.py's
    load_trace reads both trace forms)."""
    trace = load_trace(file)
    dims, n, pos = trace["dims"], trace["node_count"], trace["positions"]
    frames = [[pos[(f * (n + 1) + p) * dims:(f * (n + 1) + p + 1) * dims] for p in range(n + 1)]
              for f in range(len(trace["times"]))]
    return dims, frames, trace["limbs"], trace["times"]


def targets(points, times, frames, dims):
    """The path's target for every frame, in metres (docs/model.md 5.8)."""
    h = max(p[dims - 1] for p in frames[0][:-1])
    s = max(h, 0.05)
    origin = [frames[0][0][d] - s * points[0][d] for d in range(dims - 1)] + [0.0]
    u_list = fractions(points, times)
    last = len(frames) - 1
    out = [[o + s * c for o, c in zip(origin, point_at(points, u_list, f / last))]
           for f in range(len(frames))]
    return out, s


def fit(xs, ys, x0, y0, w, h, pad=12, equal=True):
    lo_x, hi_x, lo_y, hi_y = min(xs), max(xs), min(ys), max(ys)
    sx = (w - 2 * pad) / max(hi_x - lo_x, 1e-6)
    sy = (h - 2 * pad) / max(hi_y - lo_y, 1e-6)
    if equal:
        sx = sy = min(sx, sy)
    cx, cy = (lo_x + hi_x) / 2, (lo_y + hi_y) / 2
    return lambda x, y: (x0 + w / 2 + (x - cx) * sx, y0 + h / 2 - (y - cy) * sy)


def polyline(pts, colour, width, dash=None):
    d = " ".join(f"{x:.1f},{y:.1f}" for x, y in pts)
    extra = f' stroke-dasharray="{dash}"' if dash else ""
    return (f'<polyline points="{d}" fill="none" stroke="{colour}" '
            f'stroke-width="{width}" stroke-linejoin="round"{extra}/>')


def row(label, file, points, times, y0):
    dims, frames, limbs, ts = trace_of(file)
    goal, scale = targets(points, times, frames, dims)
    head = [f[0] for f in frames]
    lines = label.split("|")
    out = [f'<text x="8" y="{y0 + 24}" font-size="13" font-weight="bold">{escape(lines[0])}</text>']
    for i, line in enumerate(lines[1:]):
        out.append(f'<text x="8" y="{y0 + 44 + 16 * i}" font-size="12">{escape(line)}</text>')
    out.append(f'<text x="8" y="{y0 + 48 + 16 * len(lines)}" font-size="11" fill="#666">'
               f'standing height {scale:.2f} m</text>')
    x0 = LABEL_W
    out.append(f'<rect x="{x0}" y="{y0}" width="{PLOT_W}" height="{ROW_H - GAP}" '
               'fill="#fbfbf8" stroke="#ddd"/>')
    if dims == 2:
        every = [f for f in range(len(frames)) if f % max(1, round(len(frames) / 10)) == 0]
        xs = [p[0] for f in every for p in frames[f]] + [g[0] for g in goal] + [h[0] for h in head]
        ys = [0.0] + [p[1] for f in every for p in frames[f]] + [g[1] for g in goal]
        to = fit(xs, ys, x0, y0, PLOT_W, ROW_H - GAP)
        gx0, gy = to(min(xs), 0)
        gx1, _ = to(max(xs), 0)
        out.append(f'<line x1="{x0}" y1="{gy:.1f}" x2="{x0 + PLOT_W}" y2="{gy:.1f}" '
                   'stroke="#6b5" stroke-width="2"/>')
        for f in every:
            for a, b in limbs:
                (ax, ay), (bx, by) = to(*frames[f][a]), to(*frames[f][b])
                out.append(f'<line x1="{ax:.1f}" y1="{ay:.1f}" x2="{bx:.1f}" y2="{by:.1f}" '
                           'stroke="#bbb" stroke-width="1.5"/>')
        out.append(polyline([to(*g) for g in goal], "#d33", 2.5, "6 4"))
        out.append(polyline([to(*p) for p in head], "#2563c9", 2))
    else:
        # From above: x right, y up the page.
        map_w = PLOT_W - PROFILE_W - 10
        every = [f for f in range(len(frames)) if f % max(1, round(len(frames) / 10)) == 0]
        xs = [p[0] for f in every for p in frames[f]] + [g[0] for g in goal]
        ys = [p[1] for f in every for p in frames[f]] + [g[1] for g in goal]
        to = fit(xs, ys, x0, y0, map_w, ROW_H - GAP)
        for f in every:
            for a, b in limbs:
                (ax, ay), (bx, by) = to(*frames[f][a][:2]), to(*frames[f][b][:2])
                out.append(f'<line x1="{ax:.1f}" y1="{ay:.1f}" x2="{bx:.1f}" y2="{by:.1f}" '
                           'stroke="#bbb" stroke-width="1.5"/>')
        out.append(polyline([to(*g[:2]) for g in goal], "#d33", 2.5, "6 4"))
        out.append(polyline([to(*p[:2]) for p in head], "#2563c9", 2))
        out.append(f'<text x="{x0 + 6}" y="{y0 + 14}" font-size="10" fill="#666">from above</text>')
        # Height over time.
        px0 = x0 + map_w + 10
        out.append(f'<line x1="{px0 - 5}" y1="{y0}" x2="{px0 - 5}" y2="{y0 + ROW_H - GAP}" stroke="#ddd"/>')
        heights = [g[2] for g in goal] + [p[2] for p in head] + [0.0]
        to_h = fit(ts, heights, px0, y0, PROFILE_W, ROW_H - GAP, equal=False)
        out.append(polyline([to_h(t, g[2]) for t, g in zip(ts, goal)], "#d33", 2.5, "6 4"))
        out.append(polyline([to_h(t, p[2]) for t, p in zip(ts, head)], "#2563c9", 2))
        _, gy = to_h(0, 0)
        out.append(f'<line x1="{px0}" y1="{gy:.1f}" x2="{px0 + PROFILE_W}" y2="{gy:.1f}" '
                   'stroke="#6b5" stroke-width="2"/>')
        out.append(f'<text x="{px0 + 4}" y="{y0 + 14}" font-size="10" fill="#666">'
                   'head height over time</text>')
    return "\n".join(out)


def main(argv):
    if len(argv) < 5:
        sys.exit(__doc__)
    out_file, path_file, title, rows = argv[1], argv[2], argv[3], argv[4:]
    parts = []
    y = 40
    for spec in rows:
        label, file = spec.rsplit("=", 1)
        dims = trace_of(file)[0]
        points, times = read_path(path_file, dims)
        parts.append(row(label, file, points, times, y))
        y += ROW_H
    width = LABEL_W + PLOT_W + 10
    legend = ('<line x1="{0}" y1="22" x2="{1}" y2="22" stroke="#d33" stroke-width="2.5" '
              'stroke-dasharray="6 4"/><text x="{2}" y="26" font-size="12">the drawn path</text>'
              '<line x1="{3}" y1="22" x2="{4}" y2="22" stroke="#2563c9" stroke-width="2"/>'
              '<text x="{5}" y="26" font-size="12">the head</text>').format(
                  width - 300, width - 270, width - 264, width - 150, width - 120, width - 114)
    svg = (f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{y}" '
           f'font-family="sans-serif"><rect width="100%" height="100%" fill="white"/>'
           f'<text x="8" y="26" font-size="15" font-weight="bold">{escape(title)}</text>'
           f'{legend}\n' + "\n".join(parts) + "\n</svg>\n")
    open(out_file, "w").write(svg)


if __name__ == "__main__":
    main(sys.argv)
