"""Issue 21's random search: mu = 1 L-pusher stacks and rows, moved, rotated and scaled, with
``contacts: auto``; every P of the facet method is checked by the exact oracle
(tests/exact_oracle.py: floats read as the rationals they are). Reports the false P count.

    nice .venv/bin/python benchmarks/search_l_pusher.py --assemblies 2000 --seed 0
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from exact_oracle import ExactProblem  # noqa: E402

from stable_transport.errors import StableTransportError  # noqa: E402
from stable_transport.labels import analyze  # noqa: E402
from stable_transport.scenario import scenario_from_dict  # noqa: E402
from stable_transport.twist import cor_twist, translation_twist  # noqa: E402


def l_pusher_scenario(rng: np.random.Generator) -> dict:
    """1-3 blocks in an L pusher (stacked against its wall, or in a row on its floor), mu = 1,
    then rotated, scaled 1e-3..1e4 and shifted up to 1e7 assembly sizes."""
    m = int(rng.integers(1, 4))
    stack = bool(rng.integers(2))
    blocks, x0, y0 = [], 0.0, 0.0
    for _ in range(m):
        w, h = (float(v) for v in np.round(rng.uniform(0.5, 3.0, 2), 2))
        blocks.append([[x0, y0], [x0 + w, y0], [x0 + w, y0 + h], [x0, y0 + h]])
        if stack:
            y0 += h
        else:
            x0 += w
    W, H = x0 + 4.0, y0 + 4.0
    pusher = [[-1, -1], [W, -1], [W, 0], [0, 0], [0, H], [-1, H]]
    phi = rng.uniform(0, 2 * np.pi)
    scale = 10.0 ** rng.uniform(-3, 4)
    size = scale * max(W, H)
    shift = rng.uniform(-1, 1, 2) * size * 10.0 ** rng.uniform(0, 7)
    R = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])

    def mv(pts):
        return [[float(v) for v in R @ (scale * np.asarray(p, float)) + shift] for p in pts]

    return {"name": "search", "gravity": 9.81, "pusher": {"polygon": mv(pusher)},
            "parts": [{"name": f"b{i}", "polygon": mv(b), "mass": 1.0, "mu_support": 0.3}
                      for i, b in enumerate(blocks)],
            "contact_mu": 1.0, "contacts": "auto"}


def twists(a, rng, k):
    pts = np.vstack([p.polygon for p in a.parts])
    c, size = 0.5 * (pts.min(0) + pts.max(0)), float(np.ptp(pts, axis=0).max())
    rho = size * np.exp(rng.uniform(np.log(0.3), np.log(20.0), k - k // 2))
    psi = rng.uniform(0, 2 * np.pi, len(rho))
    cor = c + rho[:, None] * np.column_stack([np.cos(psi), np.sin(psi)])
    return np.vstack([translation_twist(rng.uniform(0, 2 * np.pi, k // 2)),
                      cor_twist(cor, rng.choice([-1.0, 1.0], len(rho)))])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--assemblies", type=int, default=2000)
    ap.add_argument("--twists", type=int, default=12)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    stats = dict(assemblies=0, skipped=0, twists=0, P=0, I=0, U=0, false_p=0, fragile=0,
                 lp_disagree=0)
    t0 = time.perf_counter()
    for i in range(args.assemblies):
        try:
            a = scenario_from_dict(l_pusher_scenario(rng)).assembly
        except StableTransportError:
            stats["skipped"] += 1
            continue
        t = twists(a, rng, args.twists)
        res = analyze(a, t)
        stats["assemblies"] += 1
        stats["twists"] += len(t)
        stats["fragile"] += bool(res.fragile)
        for lab in "PIU":
            stats[lab] += int(np.sum(res.labels == lab))
        oracle = ExactProblem(a)
        for j in np.flatnonzero(res.labels == "P"):
            if not oracle.exact_p(t[j]):
                stats["false_p"] += 1
                print(f"FALSE P: assembly {i}, twist {t[j].tolist()}", flush=True)
        tr = np.flatnonzero(t[:, 2] == 0)  # translations: cheap for the LP method
        lp = analyze(a, t[tr], method="lp").labels
        f = res.labels[tr]
        stats["lp_disagree"] += int(np.sum(((f == "P") & (lp == "I")) | ((f == "I") & (lp == "P"))))
        if (i + 1) % 25 == 0:
            print(f"{i + 1}: {stats} ({time.perf_counter() - t0:.0f} s)", flush=True)
    print(f"done: {stats} in {time.perf_counter() - t0:.0f} s")
    return 1 if stats["false_p"] or stats["lp_disagree"] else 0


if __name__ == "__main__":
    raise SystemExit(main())
