"""Predicted label vs simulated outcome, both support models side by side (issue 9 targets).

For each ``scenarios/*.yaml`` and seed: seeded random candidate twists (CORs uniform in a box of
``--spread`` assembly sizes around the assembly, either sense, and 25 % translations) are
labelled by :func:`stable_transport.labels.classify`; the first ``--per-label`` P and I twists
are pushed in MuJoCo with each support model (``coulomb``: Coulomb support friction over a
uniform pressure distribution, the default; ``contact``: the former floor contact), default
protocol (the fastest point travels 2 assembly sizes) and the one verdict of
:func:`stable_transport.simulation.assess` ("held" = every part within 2 % of the assembly size
and 2 degrees of its start pose in the pusher frame, and slipping at most 1 mm per metre
pushed; "sliding" and "broken" count as not held). P pushes also get the
uniqueness verdict (uniqueness.py); P pushes that broke are re-run with hard contacts (DART,
when ``dartpy`` is installed) to tell simulator artefacts from real non-unique solutions.

Then the single block on a mu = 0.5 fence: the largest translation angle whose verdict is
"held" (bisected to 0.05 deg) and the verdict's slip rates beyond, against Coulomb's
``sin(a) - mu cos(a)``.

``--support random`` (or ``dipod``/``tripod``) pushes every twist over its own seeded pressure
distribution (seed ``--support-seed + 1000 x seed + k`` for the k-th push of a label) lying on
the area the labelling support model certifies (``SimConfig.support_on = "model"``: the disk of
radius r about the CM for ``paper``, the part polygon or its ``support_area`` for
``footprint``). ``--label-models paper footprint`` labels the same candidates with each support
model (``footprint``: the scenario with ``support_model: footprint`` at the top) and reports
held/broken per model: issue 17's "agreement under random support at least as good as paper".
``--new-p N`` adds rows ``P*``: N twists footprint labels P and paper does not (where the
footprint claims more than the paper, the place a false P would be).

Targets: P held >= 99 % (frictionless) and >= 95 % (frictional); I broken >= 95 %; the block
holds to within 0.5 deg of atan(mu) and slides at the Coulomb rate +-5 %. (Planned frictional
trajectories: ``benchmarks/sim_planned.py``.)

    PYTHONPATH=. python benchmarks/sim_agreement.py --per-label 8 --seeds 0 1
    PYTHONPATH=. python benchmarks/sim_agreement.py --support random --label-models paper \
        footprint --models coulomb --no-block --no-dart --scenarios "scenarios/open_floor.yaml"
"""

from __future__ import annotations

import argparse
import copy
import glob
import math
import time
from collections import Counter
from dataclasses import replace

import numpy as np
from tqdm import tqdm

from stable_transport import simulation as sim
from stable_transport.labels import classify
from stable_transport.model import PUSHER, Assembly, Contact, Part, Pusher
from stable_transport.scenario import load_scenario, scenario_from_dict
from stable_transport.twist import cor_twist, translation_twist
from stable_transport.uniqueness import uniqueness

MODELS = {"coulomb": sim.DEFAULT_CONFIG, "contact": sim.CONTACT_FLOOR}


def candidates(assembly, rng: np.random.Generator, n: int, spread: float) -> np.ndarray:
    """``n`` random twists: CORs in a box around the assembly (both senses), 25 % translations."""
    pts = np.vstack([p.polygon for p in assembly.parts])
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    size = sim.assembly_size(assembly)
    n_tr = n // 4
    cors = centre + (rng.random((n - n_tr, 2)) - 0.5) * 2 * spread * size
    sense = rng.choice([-1.0, 1.0], size=n - n_tr)
    return np.vstack([cor_twist(cors, sense), translation_twist(rng.random(n_tr) * 2 * np.pi)])


def label_variant(sc, model: str):
    """The scenario labelled with support model ``model`` (``paper``: as written;
    ``footprint``: ``support_model: footprint`` at the top, parts' own keys kept)."""
    if model == "paper":
        return sc
    data = copy.deepcopy(sc.raw)
    data["support_model"] = model
    return scenario_from_dict(data, file=str(sc.path))


def push_models(asm, units, names, support: str, seed: int):
    """MuJoCo models per floor model; the coulomb floor with pressure ``support`` on the
    labelling model's area (``support_on="model"``) unless ``support`` is uniform."""
    out = {}
    for m in names:
        cfg = MODELS[m]
        if m == "coulomb" and support != "uniform":
            cfg = replace(cfg, support=support, support_seed=seed, support_on="model")
        out[m] = sim.build_model(asm, units, cfg)
    return out


def fence_block(mu: float = 0.5) -> Assembly:
    block = Part("block", [(0, -20), (40, -20), (40, 20), (0, 20)], 1.0, 0.5)
    pusher = Pusher([(-10, -50), (0, -50), (0, 50), (-10, 50)])
    return Assembly((block,), pusher, [Contact(0, PUSHER, (0, -20), (1, 0), mu),
                                       Contact(0, PUSHER, (0, 20), (1, 0), mu)])


def block_push(sm, deg: float, engine=None):
    """The verdict of a 2-size translation at ``deg`` (MuJoCo, or ``engine.simulate``)."""
    run = engine.simulate if engine is not None else sim.simulate
    res = run(sm, sim.twist_motion(sm, translation_twist(math.radians(deg))[0]))
    return sim.assess(res, sm.assembly, sm.config)


def slip_rate(sm, deg: float, engine=None) -> float:
    """The verdict's slip rate (length per length pushed) of that push."""
    return block_push(sm, deg, engine).slip_rate


def block_report(models, dart_ok: bool) -> list[str]:
    mu = 0.5
    cone = math.degrees(math.atan(mu))
    lines = [f"\nsingle block on a mu = {mu} fence (Coulomb: holds to {cone:.2f} deg)"]
    angles = (27.0, 28.0, 30.0, 35.0, 45.0)
    lines.append(f"{'model':>8} {'hold limit':>10} {'|err|':>6} "
                 + " ".join(f"{a:>5.0f}deg" for a in angles) + "   (slip mm/m; Coulomb in [])")
    coul = [1e3 * (math.sin(math.radians(a)) - mu * math.cos(math.radians(a))) for a in angles]
    lines.append(f"{'Coulomb':>8} {cone:>10.2f} {'':>6} " + " ".join(f"{c:>8.2f}" for c in coul))
    met = True
    for name in models:
        cfg = replace(MODELS[name], stop_factor=0)
        sm = sim.build_model(fence_block(mu), {"length": "mm", "mass": "kg"}, cfg)
        lo, hi = 20.0, 30.0
        while hi - lo > 0.05:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if block_push(sm, mid).assembled else (lo, mid)
        rates = [1e3 * slip_rate(sm, a) for a in angles]
        ok_hold = abs(lo - cone) <= 0.5
        ok_rate = all(abs(r - c) <= 0.05 * c for r, c in zip(rates, coul, strict=True))
        if name == "coulomb":
            met = ok_hold and ok_rate
        lines.append(f"{name:>8} {lo:>10.2f} {abs(lo - cone):>6.2f} "
                     + " ".join(f"{r:>8.2f}" for r in rates)
                     + f"   hold {'met' if ok_hold else 'MISSED'}, rate "
                       f"{'met' if ok_rate else 'MISSED'}")
    if dart_ok:
        from stable_transport.simulation import dart

        cfg = replace(sim.DEFAULT_CONFIG, stop_factor=0)
        sm = sim.build_model(fence_block(mu), {"length": "mm", "mass": "kg"}, cfg)

        rates = [1e3 * slip_rate(sm, a, dart) for a in angles]
        held = block_push(sm, 26.5, dart).assembled
        lines.append(f"{'dart':>8} {'(26.5 ok)' if held else '(26.5 slid)':>10} "
                     f"{'':>6} " + " ".join(f"{r:>8.2f}" for r in rates))
    lines.append(f"block target (coulomb): {'met' if met else 'MISSED'}")
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", default="scenarios/*.yaml", help="glob of scenario files")
    ap.add_argument("--per-label", type=int, default=8, help="P and I twists per scenario")
    ap.add_argument("--candidates", type=int, default=2000)
    ap.add_argument("--spread", type=float, default=3.0, help="COR box half-size / size")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--models", nargs="+", default=list(MODELS), choices=list(MODELS))
    ap.add_argument("--no-dart", action="store_true", help="skip the DART re-runs")
    ap.add_argument("--no-block", action="store_true", help="skip the single-block table")
    ap.add_argument("--support", default="uniform", choices=list(sim.SUPPORTS),
                    help="pressure distribution of the coulomb floor (non-uniform: seeded per "
                         "push, on the labelling model's support area)")
    ap.add_argument("--support-seed", type=int, default=0, help="base seed of --support")
    ap.add_argument("--label-models", nargs="+", default=["paper"],
                    choices=["paper", "footprint"], help="support models that label the twists")
    ap.add_argument("--new-p", type=int, default=0, metavar="N",
                    help="also push N twists (row 'P*') that footprint labels P and paper not")
    a = ap.parse_args(argv)
    try:
        import dartpy  # noqa: F401

        dart_ok = not a.no_dart
    except ImportError:
        dart_ok = False

    rows = []
    t0, c0 = time.time(), time.process_time()
    files = sorted(glob.glob(a.scenarios))
    disputed = []
    for path in tqdm(files, desc="scenarios", leave=False):
        base = load_scenario(path)
        for lm in a.label_models:
            sc = label_variant(base, lm)
            asm = sc.assembly
            mu = max((c.mu for c in asm.contacts), default=0.0)
            fixed = (push_models(asm, sc.units, a.models, "uniform", 0)
                     if a.support == "uniform" else None)
            for seed in a.seeds:
                tw = candidates(asm, np.random.default_rng(seed), a.candidates, a.spread)
                labels = classify(asm, tw)
                groups = [("P", labels == "P", a.per_label), ("I", labels == "I", a.per_label)]
                if lm != "paper" and a.new_p:
                    groups.append(("P*", (labels == "P") & (classify(base.assembly, tw) != "P"),
                                   a.new_p))
                for lab, sel, count in groups:
                    chosen = tw[sel][:count]
                    row = dict(name=sc.name, lm=lm, mu=mu, seed=seed, label=lab, n=len(chosen))
                    if lab != "I" and len(chosen):
                        u = uniqueness(asm, chosen, labels=np.full(len(chosen), "P"))
                        row["nonunique"] = sum(x is False for x in u.unique)
                        row["undecided"] = sum(x is None for x in u.unique)
                    outs = {m: [] for m in a.models}
                    sms_k = []
                    for k, t in enumerate(chosen):
                        sms = fixed or push_models(asm, sc.units, a.models, a.support,
                                                   a.support_seed + 1000 * seed + k)
                        sms_k.append(sms)
                        for m in a.models:
                            outs[m].append(sim.push(sms[m], t)[0])
                    for m in a.models:
                        row[m] = sum(o.assembled for o in outs[m])
                        row[m + "_fail"] = Counter(o.failure for o in outs[m] if not o.assembled)
                        if lab != "I" and m == "coulomb" and len(chosen):
                            broke = [k for k, o in enumerate(outs[m]) if not o.assembled]
                            row["broke_nonunique"] = sum(u.unique[k] is False for k in broke)
                            row["unique_n"] = sum(x is True for x in u.unique)
                            row["unique_held"] = sum(x is True and o.assembled
                                                     for x, o in zip(u.unique, outs[m],
                                                                     strict=True))
                            for k in broke:
                                disputed.append((sc, sms_k[k][m], chosen[k], u.unique[k]))
                                print(f"BROKEN P: {sc.name} ({lm}) seed {seed} twist "
                                      f"{np.round(chosen[k], 6).tolist()} support seed "
                                      f"{a.support_seed + 1000 * seed + k}: "
                                      f"{outs[m][k].failure}", flush=True)
                    rows.append(row)
    dt, dc = time.time() - t0, time.process_time() - c0

    head = (f"{'scenario':<40} {'model':>9} {'mu':>4} {'seed':>4} {'pred':>4} {'n':>3} "
            + " ".join(f"{m + ' held':>12}" for m in a.models)
            + f" {'P non-unique':>12} {'broken P non-unique':>19}")
    print(head)
    print("-" * len(head))
    for r in rows:
        extra = (f" {r.get('nonunique', 0):>12} {r.get('broke_nonunique', 0):>19}"
                 if r["label"] != "I" else "")
        print(f"{r['name'][:40]:<40} {r['lm']:>9} {r['mu']:>4.2g} {r['seed']:>4} "
              f"{r['label']:>4} {r['n']:>3} " + " ".join(f"{r[m]:>12}" for m in a.models) + extra)

    print("\nsummary (held / pushed), targets: P held >= 99 % frictionless, >= 95 % frictional;"
          " I broken >= 95 %")
    print(f"  pressure: {a.support}" + (f" (seeded per push from {a.support_seed}, on each "
                                        "labelling model's support area)"
                                        if a.support != "uniform" else ""))
    for lm in a.label_models:
        for fr, lab in [(f, x) for f in ("frictionless", "frictional") for x in ("P", "I", "P*")]:
            sel = [r for r in rows if (r["mu"] == 0) == (fr == "frictionless") and
                   r["label"] == lab and r["lm"] == lm]
            n = sum(r["n"] for r in sel)
            if not n:
                continue
            parts = []
            for m in a.models:
                held = sum(r[m] for r in sel)
                share = held / n if lab != "I" else (n - held) / n
                need = (0.99 if fr == "frictionless" else 0.95) if lab != "I" else 0.95
                what = "held" if lab != "I" else "broken"
                parts.append(f"{m}: {what} {held if lab != 'I' else n - held}/{n} = "
                             f"{100 * share:.1f} % ({'met' if share >= need else 'MISSED'})")
            if lab != "I" and "coulomb" in a.models:
                un = sum(r.get("unique_n", 0) for r in sel)
                parts.append(f"unique ones held {sum(r.get('unique_held', 0) for r in sel)}"
                             f"/{un}")
            print(f"  {lm:>9} {fr:>12}, predicted {lab}: " + "; ".join(parts))
    nu = sum(r.get("nonunique", 0) for r in rows)
    bnu = sum(r.get("broke_nonunique", 0) for r in rows)
    nbroke = sum(r["n"] - r["coulomb"] for r in rows if r["label"] != "I") \
        if "coulomb" in a.models else 0
    print(f"  uniqueness: {nu} P pushes non-unique; of the {nbroke} P pushes that broke "
          f"(coulomb), {bnu} are non-unique")
    if dart_ok and disputed:
        from stable_transport.simulation import dart

        print("\nbroken P pushes re-run with hard contacts (DART):")
        for sc, sm, tw, uq in disputed:
            o = sim.assess(dart.simulate(sm, sim.twist_motion(sm, tw)), sc.assembly, sm.config)
            print(f"  {sc.name[:40]:<40} twist {np.round(tw, 3).tolist()} unique={uq}: "
                  f"DART {'held' if o.assembled else 'broke (' + str(o.failure) + ')'}")
    if not a.no_block:
        for line in block_report(a.models, dart_ok):
            print(line)
    print(f"\n{sum(r['n'] for r in rows) * len(a.models)} pushes in {dt:.0f} s wall, "
          f"{time.process_time() - c0:.0f} s CPU (scenario part {dc:.0f} s CPU); "
          f"seeds {a.seeds}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
