"""Predicted label vs MuJoCo outcome for random P and I twists of every shipped scenario.

For each ``scenarios/*.yaml``: seeded random candidate twists (CORs uniform in a box of
``--spread`` assembly sizes around the assembly, either sense, and 25 % translations) are
labelled by :func:`stable_transport.labels.classify`; the first ``--per-label`` P and I twists
are pushed in MuJoCo (default :class:`stable_transport.simulation.SimConfig`: the fastest point
travels 2 assembly sizes; "assembled" = every part within 2 % of the assembly size and 2 degrees
of its start pose in the pusher frame). The table counts the outcomes per predicted label.

What to expect (Sections II and VII): with frictionless contacts, P twists must stay assembled;
with contact friction P is only a consistent solution and I twists may still hold.

    PYTHONPATH=. python benchmarks/sim_agreement.py --per-label 8 --seed 0
"""

from __future__ import annotations

import argparse
import glob
import time
from collections import Counter

import numpy as np
from tqdm import tqdm

from stable_transport import simulation as sim
from stable_transport.labels import classify, margin
from stable_transport.scenario import load_scenario
from stable_transport.twist import cor_twist, translation_twist

FAILURES = ("parts separated", "separated from the pusher", "rotated about a corner",
            "slid along the pusher")
SHORT = {"parts separated": "parts-sep", "separated from the pusher": "left-pusher",
         "rotated about a corner": "rotated", "slid along the pusher": "slid"}


def candidates(assembly, rng: np.random.Generator, n: int, spread: float) -> np.ndarray:
    """``n`` random twists: CORs in a box around the assembly (both senses), 25 % translations."""
    pts = np.vstack([p.polygon for p in assembly.parts])
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    size = sim.assembly_size(assembly)
    n_tr = n // 4
    cors = centre + (rng.random((n - n_tr, 2)) - 0.5) * 2 * spread * size
    sense = rng.choice([-1.0, 1.0], size=n - n_tr)
    return np.vstack([cor_twist(cors, sense), translation_twist(rng.random(n_tr) * 2 * np.pi)])


def _median(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(np.median(x)) if len(x) else float("nan")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", default="scenarios/*.yaml", help="glob of scenario files")
    ap.add_argument("--per-label", type=int, default=8, help="P and I twists per scenario")
    ap.add_argument("--candidates", type=int, default=2000)
    ap.add_argument("--spread", type=float, default=3.0, help="COR box half-size / size")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--mu", type=float, default=None,
                    help="override the contact friction in the simulation (default: scenario's)")
    a = ap.parse_args(argv)

    rows = []
    t0 = time.time()
    files = sorted(glob.glob(a.scenarios))
    for path in tqdm(files, desc="scenarios", leave=False):
        sc = load_scenario(path)
        asm = sc.assembly
        rng = np.random.default_rng(a.seed)
        tw = candidates(asm, rng, a.candidates, a.spread)
        labels = classify(asm, tw)
        cfg = sim.SimConfig(mu_override=a.mu)
        sm = sim.build_model(asm, sc.units, cfg)
        mus = [c.mu for c in asm.contacts] if a.mu is None else [a.mu]
        for lab in ("P", "I"):
            chosen = tw[labels == lab][: a.per_label]
            outs = [sim.push(sm, t)[0] for t in tqdm(chosen, desc=f"{sc.name[:20]} {lab}",
                                                      leave=False)]
            mg = margin(asm, chosen) if lab == "P" and len(chosen) else np.zeros(len(chosen))
            ok = np.array([o.assembled for o in outs], dtype=bool)
            fails = Counter(o.failure for o in outs if not o.assembled)
            drift = [o.max_drift / o.drift_threshold for o in outs]
            rows.append(dict(name=sc.name, file=path, mu=max(mus, default=0.0), label=lab,
                             n=len(outs), held=sum(o.assembled for o in outs), fails=fails,
                             drift=float(np.median(drift)) if drift else float("nan"),
                             pen=max((o.max_penetration / o.drift_threshold for o in outs),
                                     default=float("nan")),
                             m_held=_median(mg[ok]), m_broke=_median(mg[~ok])))
    dt = time.time() - t0

    head = (f"{'scenario':<44} {'mu':>4} {'pred':>4} {'n':>3} {'held':>4} "
            + " ".join(f"{SHORT[f]:>11}" for f in FAILURES)
            + f" {'med drift/thr':>13} {'max pen/thr':>11} {'P margin held|broke':>19}")
    print(head)
    print("-" * len(head))
    for r in rows:
        print(f"{r['name'][:44]:<44} {r['mu']:>4.2g} {r['label']:>4} {r['n']:>3} {r['held']:>4} "
              + " ".join(f"{r['fails'][f]:>11}" for f in FAILURES)
              + f" {r['drift']:>13.3f} {r['pen']:>11.3f}"
              + (f" {r['m_held']:>9.3f}|{r['m_broke']:<9.3f}" if r["label"] == "P" else ""))
    tot = Counter()
    for r in rows:
        key = ("frictionless" if r["mu"] == 0 else "frictional", r["label"])
        tot[key + ("n",)] += r["n"]
        tot[key + ("held",)] += r["held"]
    print("\nsummary (held / pushed):")
    for fr in ("frictionless", "frictional"):
        for lab in ("P", "I"):
            n = tot[(fr, lab, "n")]
            if n:
                print(f"  {fr:>12} contacts, predicted {lab}: {tot[(fr, lab, 'held')]} / {n}")
    print(f"{sum(r['n'] for r in rows)} pushes in {dt:.1f} s (seed {a.seed})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
