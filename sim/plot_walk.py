#!/usr/bin/env python3
"""Draw walks of the simulated robot as one SVG picture, from robot_sim.py's --trace CSV and
--json summary: for each walk, the floor seen from above (x forward to the right, y to the left
upwards) with each touchdown's sole (the URDF's 0.13 x 0.08 m foot box, 0.01 m ahead of the sole
frame), the centre of pressure's path (red where it is outside the support the node planned),
the pushes (an arrow at the pelvis), and below it the centre of pressure's margin to the planned
support over time (mm, > 0 inside). Standard library only.

    plot_walk.py --out walk.svg LABEL TRACE.csv SUMMARY.json [LABEL TRACE.csv SUMMARY.json ...]
"""

import argparse
import csv
import json
import math
import sys

SOLE_L, SOLE_W, SOLE_DX = 0.13, 0.08, 0.01
WIDTH = 900
TOP_H = 190
STRIP_H = 90
GAP = 40


def load(trace, summary):
    rows = []
    with open(trace) as f:
        for r in csv.DictReader(f):
            rows.append({k: float(v) for k, v in r.items()})
    with open(summary) as f:
        s = json.load(f)
    return rows, s


def esc(t):
    return t.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("walks", nargs="+", help="LABEL TRACE.csv SUMMARY.json, repeated")
    a = ap.parse_args()
    if len(a.walks) % 3:
        sys.exit("plot_walk.py: the walks come as LABEL TRACE.csv SUMMARY.json triples")
    walks = [(a.walks[i], *load(a.walks[i + 1], a.walks[i + 2])) for i in range(0, len(a.walks), 3)]
    # Each walk from 0.5 s before its start (when /zmp told it) on, its times since that start.
    for _, rows, s in walks:
        w = s.get("walk_start_s") or 0.0
        rows[:] = [dict(r, t=r["t"] - w) for r in rows if r["t"] >= w - 0.5]
    t0 = min(rows[0]["t"] for _, rows, _ in walks)
    t1 = max(rows[-1]["t"] for _, rows, _ in walks)

    # One scale for every walk's top view, fitted to the widest.
    xs = [r["cop_x"] for _, rows, _ in walks for r in rows if math.isfinite(r["cop_x"])]
    xs += [f["x_m"] for _, _, s in walks for f in s["footsteps"]]
    x0, x1 = min(xs) - 0.1, max(xs) + 0.1
    y0, y1 = -0.16, 0.16
    sx = (WIDTH - 120) / (x1 - x0)
    top_scale = min(sx, (TOP_H - 20) / (y1 - y0))
    panel = TOP_H + STRIP_H + GAP + 30
    height = panel * len(walks) + 34
    legend = ('<text x="{x}" y="14" fill="#4c72b0">left sole</text>'
              '<text x="{x2}" y="14" fill="#55a868">right sole</text>'
              '<text x="{x3}" y="14" fill="#c44e52">CoP outside the planned support</text>')
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{height}" '
           f'font-family="sans-serif" font-size="12">',
           f'<rect width="{WIDTH}" height="{height}" fill="white"/>',
           legend.format(x=WIDTH - 360, x2=WIDTH - 290, x3=WIDTH - 210)]
    for k, (label, rows, s) in enumerate(walks):
        oy = 34 + k * panel
        X = lambda x: 60 + (x - x0) * top_scale
        Y = lambda y: oy + 20 + (y1 - y) * top_scale
        fell = f"fell at {s['fall_time_s']:.2f} s" if s.get("fell") else "did not fall"
        inside = 100 * (s["cop"].get("inside_planned_fraction") or 0.0)
        out.append(f'<text x="10" y="{oy + 10}" font-weight="bold">{esc(label)}: {fell}, '
                   f'{s["steps"]} touchdowns, CoP inside the planned support {inside:.2f} % of the '
                   f'time</text>')
        # 0.1 m bar.
        out.append(f'<line x1="{X(x0) + 5}" y1="{oy + TOP_H}" x2="{X(x0) + 5 + 0.1 * top_scale}" '
                   f'y2="{oy + TOP_H}" stroke="black" stroke-width="2"/>'
                   f'<text x="{X(x0) + 5}" y="{oy + TOP_H - 4}">0.1 m</text>')
        for f in s["footsteps"]:
            cx, cy = f["x_m"] + SOLE_DX, f["y_m"]
            colour = "#4c72b0" if f["side"] == "left" else "#55a868"
            out.append(f'<rect x="{X(cx - SOLE_L / 2):.1f}" y="{Y(cy + SOLE_W / 2):.1f}" '
                       f'width="{SOLE_L * top_scale:.1f}" height="{SOLE_W * top_scale:.1f}" '
                       f'fill="{colour}" fill-opacity="0.25" stroke="{colour}"/>')
        # The CoP path, one segment per ms, red where outside the planned support.
        pts = [(r["cop_x"], r["cop_y"], r["cop_margin_planned"]) for r in rows[::5]
               if math.isfinite(r["cop_x"]) and math.isfinite(r["cop_y"])]
        for (xa, ya, ma), (xb, yb, _) in zip(pts, pts[1:]):
            bad = math.isfinite(ma) and ma < 0
            out.append(f'<line x1="{X(xa):.1f}" y1="{Y(ya):.1f}" x2="{X(xb):.1f}" y2="{Y(yb):.1f}" '
                       f'stroke="{"#c44e52" if bad else "#333"}" stroke-width="{1.6 if bad else 0.8}"/>')
        # Pushes: an arrow at the pelvis when the push begins.
        on = False
        for r in rows:
            f = math.hypot(r["push_x"], r["push_y"])
            if f > 0 and not on:
                px, py = X(r["pelvis_x"]), Y(r["pelvis_y"])
                ux, uy = r["push_x"] / f, -r["push_y"] / f
                L = 40
                out.append(f'<line x1="{px - ux * L:.1f}" y1="{py - uy * L:.1f}" x2="{px:.1f}" '
                           f'y2="{py:.1f}" stroke="#8172b2" stroke-width="3"/>'
                           f'<circle cx="{px:.1f}" cy="{py:.1f}" r="4" fill="#8172b2"/>'
                           f'<text x="{px - ux * L:.1f}" y="{py - uy * L - 4:.1f}" fill="#8172b2">'
                           f'{f:.0f} N</text>')
            on = f > 0
        # The margin strip.
        sy0 = oy + TOP_H + GAP
        T = lambda t: 60 + (t - t0) / max(t1 - t0, 1e-9) * (WIDTH - 120)
        lo, hi = -0.1, 0.06
        M = lambda m: sy0 + (hi - max(lo, min(hi, m))) / (hi - lo) * STRIP_H
        out.append(f'<rect x="60" y="{sy0}" width="{WIDTH - 120}" height="{STRIP_H}" fill="none" '
                   f'stroke="#999"/><line x1="60" y1="{M(0):.1f}" x2="{WIDTH - 60}" y2="{M(0):.1f}" '
                   f'stroke="#999" stroke-dasharray="4 3"/>')
        for m, name in ((hi, f"+{hi * 1000:.0f} mm"), (0.0, "0"), (lo, f"{lo * 1000:.0f} mm")):
            out.append(f'<text x="8" y="{M(m) + 4:.1f}">{name}</text>')
        out.append(f'<text x="60" y="{sy0 + STRIP_H + 14}">{t0:.1f} s</text>'
                   f'<text x="{WIDTH - 100}" y="{sy0 + STRIP_H + 14}">{t1:.1f} s</text>'
                   f'<text x="{WIDTH / 2 - 220}" y="{sy0 - 4}">CoP margin to the planned support '
                   f'(mm, &gt; 0 inside) against the time since the walk began</text>')
        seg = [(T(r["t"]), M(r["cop_margin_planned"])) for r in rows[::10]
               if math.isfinite(r["cop_margin_planned"])]
        if seg:
            path = " ".join(f"{x:.1f},{y:.1f}" for x, y in seg)
            out.append(f'<polyline points="{path}" fill="none" stroke="#333" stroke-width="0.8"/>')
    out.append("</svg>")
    with open(a.out, "w") as f:
        f.write("\n".join(out) + "\n")


if __name__ == "__main__":
    main()
