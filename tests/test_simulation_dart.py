"""The hard-contact cross-check (DART, boxed LCP) agrees with MuJoCo on the single block and on
frictionless pushes (issue 9). Skipped without the optional ``[dart]`` extra."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("dartpy")

from stable_transport import simulation as sim  # noqa: E402
from stable_transport.labels import classify  # noqa: E402
from stable_transport.model import PUSHER, Assembly, Contact, Part, Pusher  # noqa: E402
from stable_transport.scenario import load_scenario  # noqa: E402
from stable_transport.simulation import dart  # noqa: E402
from stable_transport.twist import cor_twist, translation_twist  # noqa: E402

UNITS = {"length": "mm", "mass": "kg"}
CFG = sim.SimConfig(settle_time=0.05, ramp_time=0.1, travel_ratio=0.6, stop_factor=0)


def fence() -> Assembly:
    block = Part("block", [(0, -20), (40, -20), (40, 20), (0, 20)], 1.0, 0.5)
    pusher = Pusher([(-10, -50), (0, -50), (0, 50), (-10, 50)])
    return Assembly((block,), pusher, [Contact(0, PUSHER, (0, -20), (1, 0), 0.5),
                                       Contact(0, PUSHER, (0, 20), (1, 0), 0.5)])


def _both(asm, units, twist, cfg=CFG):
    sm = sim.build_model(asm, units, cfg)
    motion = sim.twist_motion(sm, twist)
    return [(sim.assess(r, asm, cfg), r) for r in (sim.simulate(sm, motion),
                                                   dart.simulate(sm, motion))]


def _slip(res) -> float:
    rel = res.relative[:, 0]
    h = len(rel) // 3
    return float(-(rel[-1, 1] - rel[h, 1]) / np.linalg.norm(res.pusher[-1, :2] - res.pusher[h, :2]))


def test_block_on_a_fence_agrees_with_mujoco():
    asm = fence()
    for deg, held in ((20.0, True), (35.0, False)):
        (om, rm), (od, rd) = _both(asm, UNITS, translation_twist(math.radians(deg))[0])
        coulomb = max(0.0, math.sin(math.radians(deg)) - 0.5 * math.cos(math.radians(deg)))
        for res in (rm, rd):
            assert _slip(res) == pytest.approx(coulomb, rel=0.05, abs=5e-4), deg
        # 35 deg slides 0.16 per unit pushed: far past the drift threshold over 0.6 sizes
        assert om.assembled is held and od.assembled is held


def test_frictionless_pushes_agree_with_mujoco():
    sc = load_scenario(Path(__file__).resolve().parents[1] / "scenarios" / "experiment.yaml")
    asm = sc.assembly
    tw = np.vstack([cor_twist([[-30.0, 25.0]], [1]), translation_twist(math.radians(225.0))])
    assert classify(asm, tw).tolist() == ["P", "I"]
    cfg = replace(CFG, travel_ratio=0.4)
    for twist, expect in zip(tw, (True, False), strict=True):
        (om, _), (od, _) = _both(asm, sc.units, twist, cfg)
        assert om.assembled is expect and od.assembled is expect, (twist, om, od)


def test_per_pair_friction_is_the_scenarios_part_part_mu():
    """Issue 18: the stacked pair with part-part mu 0.2 and pusher mu 0.5, translated at 110 deg
    (label I, margin -0.151): the top block is carried by the bottom one only and slides off it
    at Coulomb's rate -cos a - 0.2 sin a = 0.154 per unit pushed, in both engines. DART used to
    give every body the largest mu of its contacts (0.5 between the parts: no slip, held)."""
    from stable_transport.labels import margin
    from stable_transport.simulation.dart import pair_frictions

    sc = load_scenario(Path(__file__).resolve().parents[1] / "scenarios"
                       / "stacked_pair_friction.yaml")
    a = math.radians(110.0)
    tw = translation_twist(a)
    assert classify(sc.assembly, tw).tolist() == ["I"]
    assert float(margin(sc.assembly, tw)[0]) == pytest.approx(-0.151, abs=5e-4)
    assert pair_frictions(sc.assembly) == {(PUSHER, 0): 0.5, (PUSHER, 1): 0.5, (0, 1): 0.2}
    coulomb = -math.cos(a) - 0.2 * math.sin(a)
    for out, res in _both(sc.assembly, sc.units, tw[0]):
        slip = res.relative[:, 1, 0] - res.relative[:, 0, 0]
        pushed = np.linalg.norm(res.pusher[-1, :2] - res.pusher[0, :2])
        assert not out.assembled and out.failure == "parts separated"
        assert slip[-1] / pushed == pytest.approx(coulomb, rel=0.02)
