#!/usr/bin/env python3
"""Optimiser benchmark: CMA-ES (the PyPI `cmaes` package) against re-gait's own optimisers, at
equal numbers of cost evaluations, on both URDFs.

Every run counts the initial point as one evaluation, so a budget B means exactly B + 1 cost
evaluations for every optimiser:

- CMA-ES drives one long-lived `re-gait evaluate` subprocess (one JSON array per line in, one
  JSON object per line out). It evaluates the initial point, then whole generations; the last
  generation is cut short so the count is exact (its candidates count towards the best so far,
  but CMA-ES is not told them, since `tell` needs a whole generation).
- Our optimisers run as `re-gait optimize --iterations B/P --threads 1`, which evaluates
  1 + P * iterations; the exact count is read back from gait.yaml (`optimizer.evaluations`), with
  the final best cost (`evaluation.cost`) and the convergence history (`history[]`).

Smaller budgets are prefixes of the largest: each (URDF, optimiser, seed) is run once, to the
largest budget, and the result at a smaller budget b is the best cost after exactly b + 1
evaluations of that run. This is exact, not an approximation, because no optimiser here looks at
the budget: CMA-ES asks the same generations whatever the budget (a run to b would cut the
generation that crosses b + 1 at the same candidate), and ours run iteration by iteration with
P dividing every budget (B/P iterations are the first B/P of a longer run, bit for bit). The
wall time of a prefix is read at that point (CMA-ES) or pro-rated by evaluations (ours).

Both URDFs use their own cost settings (the 23-DOF robot's defaults; `--preset paper` for the
7-link model) and every optimiser on one URDF sees the same cost function. Seeds are 1..N.

Outputs, in --out (default target/bench-optimizers): results.json (every run with its history),
table.md (median, quartiles, min and max of the final cost per URDF x budget x optimiser) and
convergence.svg (best so far against evaluations, median over seeds, quartile band).

    benches/optimizers.sh                                   # 10 seeds, budgets 4000 and 8000
    benches/optimizers.sh --seeds 3 --budgets 4000          # a quick look
    benches/optimizers.py --binary target/release/re-gait --optimizers cmaes,eda --urdfs paper
"""

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from cmaes import CMA

# The URDFs: the parameter arguments that select each one (and its cost settings).
URDFS = {
    "robo_erectus": {"args": [], "title": "robo_erectus.urdf (23 DOF)"},
    "paper": {"args": ["--preset", "paper"], "title": "re_sagittal7.urdf (paper, 7 links)"},
}
URDF_ALIASES = {"default": "robo_erectus", "robo_erectus": "robo_erectus", "paper": "paper"}

# Our optimisers: the flags that select each, all explicit so the binary's defaults do not matter.
# `algorithm` is passed as `--algorithm` when the binary has that flag; an optimiser that needs
# it is skipped when the binary does not.
OURS = {
    "eda": {
        "label": "eda (default)",
        "algorithm": "eda",
        "needs_algorithm": True,
        "flags": ["--population", "20", "--selected", "5"],
    },
    "paper": {
        "label": "PBILc alpha 0.01 (paper)",
        "algorithm": "pbilc",
        "needs_algorithm": False,
        "flags": ["--population", "40", "--selected", "20", "--learning-rate", "0.01"],
    },
    "pbilc": {
        "label": "PBILc alpha 0.1",
        "algorithm": "pbilc",
        "needs_algorithm": False,
        "flags": ["--population", "40", "--selected", "20", "--learning-rate", "0.1"],
    },
}
CMA_LABEL = "CMA-ES (cmaes {v}, lambda {lam})"
COLOURS = {"cmaes": "#d62728", "eda": "#2ca02c", "paper": "#7f7f7f", "pbilc": "#1f77b4"}


def parse_args():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--binary", default="target/release/re-gait", help="the re-gait binary")
    ap.add_argument("--seeds", type=int, default=10, help="seeds 1..N (default 10)")
    ap.add_argument("--budgets", default="4000,8000", help="comma-separated evaluation budgets")
    ap.add_argument("--urdfs", default="robo_erectus,paper", help="robo_erectus (or default), paper")
    ap.add_argument(
        "--optimizers",
        default="cmaes,eda,paper,pbilc",
        help="comma-separated: cmaes, eda (our default), paper (PBILc alpha 0.01), pbilc (alpha 0.1)",
    )
    ap.add_argument("--jobs", type=int, default=2, help="runs at once (each uses one core)")
    ap.add_argument("--sigma", type=float, default=0.02, help="initial step size of CMA-ES, rad")
    ap.add_argument(
        "--cma-population", type=int, default=0, help="CMA-ES lambda (0: its default 4 + 3 ln n)"
    )
    ap.add_argument("--out", default="target/bench-optimizers", help="output directory")
    return ap.parse_args()


# ---------------------------------------------------------------------------------------------
# The evaluate server


class Evaluator:
    """One `re-gait evaluate` subprocess; counts every evaluation it is asked for."""

    def __init__(self, binary, urdf_args):
        self.proc = subprocess.Popen(
            [binary, "evaluate", *urdf_args],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            bufsize=1,
        )
        self.count = 0

    def costs(self, xs):
        """Costs of the candidates `xs`, written in chunks so neither pipe can fill."""
        out = []
        for i in range(0, len(xs), 32):
            chunk = xs[i : i + 32]
            self.proc.stdin.write("".join(json.dumps([float(v) for v in x]) + "\n" for x in chunk))
            self.proc.stdin.flush()
            for _ in chunk:
                line = self.proc.stdout.readline()
                if not line:
                    raise RuntimeError("re-gait evaluate ended early")
                out.append(float(json.loads(line)["cost"]))
        self.count += len(xs)
        return out

    def close(self):
        self.proc.stdin.close()
        self.proc.wait(timeout=30)


def describe(binary, urdf_args):
    out = subprocess.run(
        [binary, "evaluate", "--describe", *urdf_args], check=True, capture_output=True, text=True
    )
    return json.loads(out.stdout)


# ---------------------------------------------------------------------------------------------
# The runs


def run_cmaes(binary, urdf, budgets, seed, sigma, lam):
    """CMA-ES from the initial point to the largest budget; the result at each budget b is the
    best after exactly b + 1 evaluations."""
    d = describe(binary, URDFS[urdf]["args"])
    lower, upper = np.array(d["lower"]), np.array(d["upper"])
    x0 = np.array(d["initial"])
    opt = CMA(
        mean=x0,
        sigma=sigma,
        bounds=np.stack([lower, upper], axis=1),
        seed=seed,
        population_size=lam if lam > 0 else None,
    )
    ev = Evaluator(binary, URDFS[urdf]["args"])
    started = time.monotonic()
    last = max(budgets)
    out = {}
    try:
        best = ev.costs([x0])[0]
        history = [[ev.count, best]]
        while ev.count < last + 1:
            xs = [opt.ask() for _ in range(opt.population_size)]
            take = min(len(xs), last + 1 - ev.count)
            before = ev.count
            costs = ev.costs(xs[:take])
            for b in budgets:
                if before < b + 1 <= ev.count:
                    at = min([best] + costs[: b + 1 - before])
                    out[b] = {
                        "evaluations": b + 1,
                        "final": at,
                        "history": history + [[b + 1, at]],
                        "elapsed_s": time.monotonic() - started,
                    }
            best = min(best, min(costs))
            history.append([ev.count, best])
            if take == len(xs):
                opt.tell(list(zip(xs, costs)))
    finally:
        ev.close()
    for r in out.values():
        r["population"] = opt.population_size
    return out


def read_gait(path):
    """The fields we need from gait.yaml: evaluation.cost/feasible, optimizer.*, history[]."""
    sections, history, top, entry = {}, [], None, None
    for raw in Path(path).read_text().splitlines():
        if not raw.strip():
            continue
        if not raw.startswith(" ") and not raw.startswith("-"):
            top = raw.split(":", 1)[0]
            sections.setdefault(top, {})
            continue
        if top == "history":
            if raw.startswith("- "):
                entry = {}
                history.append(entry)
                raw = "  " + raw[2:]
            key, _, val = raw.strip().partition(":")
            entry[key] = val.strip()
        elif top in ("evaluation", "optimizer") and raw.startswith("  ") and raw[2] != " ":
            key, _, val = raw.strip().partition(":")
            sections[top][key] = val.strip()
    return sections, history


def run_ours(binary, urdf, budgets, seed, name, has_algorithm):
    """One `re-gait optimize` run to the largest budget; the result at each budget b is the best
    so far after iteration b / P (exactly b + 1 evaluations)."""
    spec = OURS[name]
    flags = list(spec["flags"])
    if has_algorithm:
        flags = ["--algorithm", spec["algorithm"], *flags]
    p = int(flags[flags.index("--population") + 1])
    bad = [b for b in budgets if b % p]
    if bad:
        raise SystemExit(f"{name}: budgets {bad} are not multiples of its population {p}")
    iterations = max(budgets) // p
    with tempfile.TemporaryDirectory(prefix="re-gait-bench-") as tmp:
        cmd = [binary, "optimize", *URDFS[urdf]["args"], *flags, "--seed", str(seed)]
        cmd += ["--iterations", str(iterations), "--threads", "1", "--quiet", "--out", tmp]
        started = time.monotonic()
        done = subprocess.run(cmd, capture_output=True, text=True)
        elapsed = time.monotonic() - started
        gait = Path(tmp) / "gait.yaml"
        # gait.yaml is written first; a later failure (the walk or a picture) does not change
        # the optimisation's result, so it is reported, not fatal.
        if done.returncode != 0 and not gait.exists():
            raise RuntimeError(f"{cmd} failed: {done.stderr.strip()}")
        warning = done.stderr.strip().splitlines()[-1] if done.returncode != 0 else None
        if warning:
            print(f"warning: {name} seed {seed} on {urdf}: {warning}", file=sys.stderr)
        sections, hist = read_gait(gait)
    opt = sections["optimizer"]
    history = [[int(h["evaluations"]), float(h["best_so_far"])] for h in hist]
    feasible = [h.get("feasible") == "true" for h in hist]
    final = float(sections["evaluation"]["cost"])
    if int(opt["evaluations"]) != max(budgets) + 1:
        raise RuntimeError(f"{cmd}: {opt['evaluations']} evaluations, not {max(budgets) + 1}")
    # On a mirror-symmetric robot the search scores one step and the answer is the whole cycle's
    # evaluation: the same cost up to rounding (a few parts in 1e11), not to the bit.
    if history and not math.isclose(history[-1][1], final, rel_tol=1e-9):
        raise RuntimeError(f"{cmd}: final cost {final} != last best_so_far {history[-1][1]}")
    out = {}
    for b in budgets:
        k = b // p
        out[b] = {
            "evaluations": history[k - 1][0],
            "final": history[k - 1][1],
            "feasible": feasible[k - 1],
            "history": history[:k],
            "elapsed_s": elapsed * (b + 1) / (max(budgets) + 1),
            "algorithm": opt.get("algorithm"),
            "population": p,
            "iterations": k,
            "command": cmd[:-1] + ["DIR"],
            "warning": warning,
        }
    return out


# ---------------------------------------------------------------------------------------------
# Statistics, table, plot


def quartiles(v):
    v = sorted(v)
    if len(v) == 1:
        return v[0], v[0]
    q = statistics.quantiles(v, n=4, method="inclusive")
    return q[0], q[2]


def summary(finals):
    q1, q3 = quartiles(finals)
    return {
        "median": statistics.median(finals),
        "q1": q1,
        "q3": q3,
        "min": min(finals),
        "max": max(finals),
        "n": len(finals),
    }


def fmt(v):
    """Six significant digits: on the 7-link model the optimisers differ in the fifth."""
    if v == 0 or (1e-3 <= abs(v) < 1e4):
        return f"{v:.6g}"
    return f"{v:.5e}"


def table(groups, labels):
    rows = [
        "| URDF | budget | optimiser | evaluations | median | Q1 to Q3 | min to max | median s |",
        "| --- | ---: | --- | ---: | ---: | ---: | ---: | ---: |",
    ]
    for (urdf, budget, name), runs in groups.items():
        s = summary([r["final"] for r in runs])
        evals = sorted({r["evaluations"] for r in runs})
        t = statistics.median(r["elapsed_s"] for r in runs)
        rows.append(
            f"| {urdf} | {budget} | {labels[name]} | {', '.join(map(str, evals))} "
            f"| {fmt(s['median'])} | {fmt(s['q1'])} to {fmt(s['q3'])} "
            f"| {fmt(s['min'])} to {fmt(s['max'])} | {t:.1f} |"
        )
    return "\n".join(rows) + "\n"


def step_at(history, e, initial):
    """Best so far after `e` evaluations (the initial cost before the first report)."""
    best = initial
    for n, b in history:
        if n > e:
            break
        best = b
    return best


def curves(groups, initial):
    """Per (urdf, budget, optimiser): evaluations grid and median/Q1/Q3 of best so far."""
    out = {}
    for (urdf, budget, name), runs in groups.items():
        grid = sorted(set(np.linspace(1, budget + 1, 101).round().astype(int).tolist()))
        med, lo, hi = [], [], []
        for e in grid:
            v = [step_at(r["history"], e, initial[urdf]) for r in runs]
            q1, q3 = quartiles(v)
            med.append(statistics.median(v))
            lo.append(q1)
            hi.append(q3)
        out[(urdf, budget, name)] = {"evaluations": grid, "median": med, "q1": lo, "q3": hi}
    return out


def svg_plot(curv, urdfs, budget, labels):
    """Hand-written SVG: one panel per URDF, log cost axis, median line and quartile band."""
    pw, ph, ml, mr, mt, mb = 420, 300, 64, 16, 34, 46
    width = len(urdfs) * (pw + ml + mr)
    height = ph + mt + mb + 22 * (len(labels) + 1)
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
        f'font-family="sans-serif" font-size="12">',
        f'<rect width="{width}" height="{height}" fill="white"/>',
    ]
    for k, urdf in enumerate(urdfs):
        keys = [key for key in curv if key[0] == urdf and key[1] == budget]
        if not keys:
            continue
        ox = k * (pw + ml + mr) + ml
        vals = [v for key in keys for v in curv[key]["q1"] + curv[key]["q3"] if v > 0]
        ylo = math.floor(math.log10(min(vals)))
        yhi = math.ceil(math.log10(max(vals)))
        if yhi == ylo:
            yhi += 1

        def px(e, ox=ox):
            return ox + pw * (e / (budget + 1))

        def py(c, ylo=ylo, yhi=yhi):
            return mt + ph * (1 - (math.log10(max(c, 10.0**ylo)) - ylo) / (yhi - ylo))

        parts.append(
            f'<rect x="{ox}" y="{mt}" width="{pw}" height="{ph}" fill="none" stroke="#333"/>'
        )
        parts.append(
            f'<text x="{ox + pw / 2}" y="{mt - 12}" text-anchor="middle" font-weight="bold">'
            f"{URDFS[urdf]['title']}, budget {budget}</text>"
        )
        for d in range(ylo, yhi + 1):
            y = py(10.0**d)
            parts.append(f'<line x1="{ox}" x2="{ox + pw}" y1="{y:.1f}" y2="{y:.1f}" stroke="#ddd"/>')
            parts.append(
                f'<text x="{ox - 6}" y="{y + 4:.1f}" text-anchor="end">1e{d}</text>'
            )
        for i in range(5):
            e = budget * i / 4
            parts.append(
                f'<text x="{px(e):.1f}" y="{mt + ph + 16}" text-anchor="middle">{int(e)}</text>'
            )
        parts.append(
            f'<text x="{ox + pw / 2}" y="{mt + ph + 34}" text-anchor="middle">'
            "cost evaluations</text>"
        )
        parts.append(
            f'<text x="{ox - 48}" y="{mt + ph / 2}" text-anchor="middle" '
            f'transform="rotate(-90 {ox - 48} {mt + ph / 2})">best cost so far (median, Q1 to Q3)'
            "</text>"
        )
        for key in keys:
            c, col = curv[key], COLOURS.get(key[2], "#000")
            upper = " ".join(f"{px(e):.1f},{py(v):.1f}" for e, v in zip(c["evaluations"], c["q3"]))
            lower = " ".join(
                f"{px(e):.1f},{py(v):.1f}"
                for e, v in reversed(list(zip(c["evaluations"], c["q1"])))
            )
            parts.append(f'<polygon points="{upper} {lower}" fill="{col}" fill-opacity="0.15"/>')
            line = " ".join(f"{px(e):.1f},{py(v):.1f}" for e, v in zip(c["evaluations"], c["median"]))
            parts.append(f'<polyline points="{line}" fill="none" stroke="{col}" stroke-width="2"/>')
    for i, (name, label) in enumerate(labels.items()):
        y = ph + mt + mb + 22 * i + 8
        col = COLOURS.get(name, "#000")
        parts.append(f'<line x1="{ml}" x2="{ml + 24}" y1="{y}" y2="{y}" stroke="{col}" stroke-width="3"/>')
        parts.append(f'<text x="{ml + 32}" y="{y + 4}">{label}</text>')
    parts.append("</svg>")
    return "\n".join(parts) + "\n"


# ---------------------------------------------------------------------------------------------


def main():
    a = parse_args()
    binary = str(Path(a.binary).resolve())
    budgets = [int(b) for b in a.budgets.split(",") if b]
    urdfs = [URDF_ALIASES[u] for u in a.urdfs.split(",") if u]
    names = [n for n in a.optimizers.split(",") if n]
    for n in names:
        if n != "cmaes" and n not in OURS:
            sys.exit(f"unknown optimiser {n!r} (known: cmaes, {', '.join(OURS)})")
    helptext = subprocess.run([binary, "optimize", "--help"], capture_output=True, text=True).stdout
    has_algorithm = "--algorithm" in helptext
    skipped = [n for n in names if n in OURS and OURS[n]["needs_algorithm"] and not has_algorithm]
    for n in skipped:
        print(f"skipping {n}: this binary's optimize has no --algorithm flag", file=sys.stderr)
    names = [n for n in names if n not in skipped]

    import cmaes

    info = {u: describe(binary, URDFS[u]["args"]) for u in urdfs}
    initial, per_eval = {}, {}
    for u in urdfs:
        ev = Evaluator(binary, URDFS[u]["args"])
        x0 = np.array(info[u]["initial"])
        initial[u] = ev.costs([x0])[0]
        rng = np.random.default_rng(0)
        xs = [np.clip(x0 + 0.02 * rng.standard_normal(x0.size), info[u]["lower"], info[u]["upper"])]
        xs = xs * 100
        t = time.monotonic()
        ev.costs(xs)
        per_eval[u] = (time.monotonic() - t) / len(xs)
        ev.close()

    lam = {u: a.cma_population or CMA(mean=np.array(info[u]["initial"]), sigma=1.0).population_size
           for u in urdfs}
    labels = {}
    for n in names:
        labels[n] = (
            CMA_LABEL.format(v=cmaes.__version__, lam="/".join(str(lam[u]) for u in urdfs))
            if n == "cmaes"
            else OURS[n]["label"]
        )
    jobs = [(u, s, n) for u in urdfs for n in names for s in range(1, a.seeds + 1)]
    cpu = sum(per_eval[u] * (max(budgets) + 1) for u, _, _ in jobs)
    print(
        f"{len(jobs)} runs; evaluation {', '.join(f'{u} {per_eval[u] * 1e3:.2f} ms' for u in urdfs)}; "
        f"estimated {cpu / 60:.1f} CPU min, about {cpu / 60 / max(1, a.jobs):.1f} min on "
        f"{a.jobs} jobs (plus CMA-ES's Python overhead)",
        file=sys.stderr,
    )

    def one(job):
        u, s, n = job
        if n == "cmaes":
            per_budget = run_cmaes(binary, u, budgets, s, a.sigma, a.cma_population)
        else:
            per_budget = run_ours(binary, u, budgets, s, n, has_algorithm)
        out = []
        for b, r in sorted(per_budget.items()):
            r.update({"urdf": u, "budget": b, "seed": s, "optimizer": n})
            out.append(r)
        print(
            f"{u:>12} {n:>6} seed {s:>2}: "
            + ", ".join(f"{r['budget']}: {r['final']:.6g}" for r in out)
            + f" ({out[-1]['evaluations']} evaluations, {out[-1]['elapsed_s']:.1f} s)",
            file=sys.stderr,
        )
        return out

    started = time.monotonic()
    with ThreadPoolExecutor(max_workers=max(1, a.jobs)) as pool:
        runs = [r for rs in pool.map(one, jobs) for r in rs]
    wall = time.monotonic() - started

    groups = {}
    for u in urdfs:
        for b in budgets:
            for n in names:
                groups[(u, b, n)] = [r for r in runs if (r["urdf"], r["budget"], r["optimizer"]) == (u, b, n)]
    for (u, b, n), rs in groups.items():
        bad = [r["seed"] for r in rs if r["evaluations"] != b + 1]
        if bad:
            print(f"warning: {u} {b} {n}: seeds {bad} did not use exactly {b + 1}", file=sys.stderr)

    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    md = table(groups, labels)
    curv = curves(groups, initial)
    header = (
        f"Final best cost, {a.seeds} seeds (1..{a.seeds}); every run evaluates the initial point "
        f"plus the budget. Initial cost: "
        + ", ".join(f"{u} {initial[u]:.4f}" for u in urdfs)
        + f". CMA-ES: sigma0 {a.sigma}, bounds = the search box, lambda "
        + ", ".join(f"{u} {lam[u]}" for u in urdfs)
        + ".\n\n"
    )
    (out / "table.md").write_text(header + md)
    (out / "convergence.svg").write_text(svg_plot(curv, urdfs, max(budgets), labels))
    result = {
        "binary": binary,
        "seeds": a.seeds,
        "budgets": budgets,
        "labels": labels,
        "initial_cost": initial,
        "seconds_per_evaluation": per_eval,
        "cmaes": {"version": cmaes.__version__, "sigma0": a.sigma, "population": lam},
        "wall_s": wall,
        "summary": [
            {"urdf": u, "budget": b, "optimizer": n, **summary([r["final"] for r in rs])}
            for (u, b, n), rs in groups.items()
        ],
        "curves": [{"urdf": u, "budget": b, "optimizer": n, **c} for (u, b, n), c in curv.items()],
        "runs": runs,
    }
    (out / "results.json").write_text(json.dumps(result, indent=1) + "\n")
    print(header + md)
    print(f"wrote {out}/table.md, results.json, convergence.svg in {wall / 60:.1f} min", file=sys.stderr)


if __name__ == "__main__":
    main()
