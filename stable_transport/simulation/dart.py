"""Hard-contact cross-check: the same push in DART (``dartpy``; optional extra ``[dart]``).

DART resolves contacts as a boxed LCP (Dantzig): rigid, complementary normal forces and
Coulomb friction (a friction pyramid; in the plane its horizontal side is exact), no
penetration spring. The scene mirrors the MuJoCo model (build.py): planar parts (DART
``PlanarJoint`` in the XY plane, coordinates x, y, theta with world-frame velocities, body
frame = assembly frame) made of box prisms, a kinematic pusher (``VELOCITY`` actuator, poses
reset every step), no floor. Support friction is the same pressure distribution with the
smooth Coulomb force applied as joint forces; here it is explicit, so its regularisation speed
is raised to ``mu_s g dt`` when that is larger (stable explicit damping), and DART runs at
``DART_TIMESTEP``.

Friction per body pair: DART gives a contact the minimum of its two shapes' coefficients
(no contact-surface handler in ``dartpy``). So every body whose pairs have different ``mu`` (the
stacked pair: part-part 0.2, pusher 0.5) carries one copy of its boxes per coefficient, each on
a welded child body, and the world's body-pair collision filter keeps, for every pair, only the
two copies with that pair's coefficient (:func:`pair_frictions`, the same rule as the MuJoCo
``<pair>`` elements). Limits: pieces must be rectangles (boxes; DART's mesh shapes need files).
Measured on this machine: wheel 18.7
MB, installed 71 MB, ``import dartpy`` 0.2 s (Drake: 42 MB wheel, 171 MB installed, 0.6 s).
"""

from __future__ import annotations

import math

import numpy as np

from .. import se2
from ..errors import UsageError
from ..model import PUSHER
from .build import SimModel, _rectangle, convex_pieces
from .config import GRAVITY_SI
from .motion import Motion
from .run import SimResult, _vertex_shift, drifted, recorded, start_poses

DART_TIMESTEP = 5e-4
"""DART's time step (s): explicit support friction needs a smaller step than MuJoCo's 2 ms."""


def available() -> bool:
    """True when ``dartpy`` imports."""
    try:
        import dartpy  # noqa: F401
    except ImportError:
        return False
    return True


def _rectilinear_boxes(poly: np.ndarray):
    """Rectangles covering a rectilinear polygon (edges along two orthogonal directions):
    grid cells of its vertex coordinates in its own axes, merged along rows; None otherwise."""
    from shapely.geometry import Point, Polygon

    e = np.roll(poly, -1, axis=0) - poly
    ang = math.atan2(e[0, 1], e[0, 0])
    c, s = math.cos(ang), math.sin(ang)
    R = np.array([[c, s], [-s, c]])  # world -> polygon axes
    q = poly @ R.T
    d = np.roll(q, -1, axis=0) - q
    scale = np.abs(d).max()
    if not np.all((np.abs(d[:, 0]) <= 1e-9 * scale) | (np.abs(d[:, 1]) <= 1e-9 * scale)):
        return None
    xs, ys = np.unique(np.round(q[:, 0], 12)), np.unique(np.round(q[:, 1], 12))
    shape = Polygon(q)
    out = []
    for j in range(len(ys) - 1):
        run = None
        for i in range(len(xs) - 1):
            inside = shape.contains(Point((xs[i] + xs[i + 1]) / 2, (ys[j] + ys[j + 1]) / 2))
            if inside and run is None:
                run = xs[i]
            if run is not None and (not inside or i == len(xs) - 2):
                x1 = xs[i + 1] if inside else xs[i]
                centre = np.array([(run + x1) / 2, (ys[j] + ys[j + 1]) / 2]) @ R
                out.append((centre, np.array([(x1 - run) / 2, (ys[j + 1] - ys[j]) / 2]), ang))
                run = None
    return out


def _boxes(poly: np.ndarray, what: str):
    """(centre, half sizes, angle) boxes making up a polygon: its convex pieces when they are
    rectangles, else a rectilinear decomposition; other shapes are refused."""
    out = [_rectangle(piece) for piece in convex_pieces(poly)]
    if all(r is not None for r in out):
        return out
    out = _rectilinear_boxes(np.asarray(poly, dtype=float))
    if out is None:
        raise UsageError(f"{what} is not made of rectangles; the dart engine builds boxes "
                         "only (use --engine mujoco)", argument="--engine")
    return out


def _shapes(dart, body, name: str, boxes, h: float, z0: float, mu: float) -> None:
    for k, (c, half, ang) in enumerate(boxes):
        sn = body.createShapeNode(dart.dynamics.BoxShape([2 * half[0], 2 * half[1], h]))
        sn.setName(f"{name}_s{k}")
        T = dart.math.Isometry3()
        T.set_translation([c[0], c[1], z0])
        T.set_rotation(dart.math.eulerXYZToMatrix([0.0, 0.0, ang]))
        sn.setRelativeTransform(T)
        sn.createCollisionAspect()
        dyn = sn.createDynamicsAspect()
        dyn.setFrictionCoeff(mu)
        dyn.setRestitutionCoeff(0.0)


def _body(dart, world, name: str, boxes, h: float, z0: float, mass: float, inertia: float,
          cm, mus: list[float]):
    """A planar skeleton; its collision shapes carry each friction coefficient of ``mus``:
    on the root body when there is one, else one copy per coefficient on a welded child body
    (mass 1e-9 of the part's) so a body-pair filter can pick, per pair, the copy with the
    pair's coefficient. Returns (skeleton, joint, {mu: body node})."""
    sk = dart.dynamics.Skeleton(name)
    jp = dart.dynamics.PlanarJointProperties()
    jp.mName = f"{name}_joint"
    joint, body = sk.createPlanarJointAndBodyNodePair(None, jp)
    joint.setXYPlane()
    carriers = {}
    if len(mus) == 1:
        _shapes(dart, body, name, boxes, h, z0, mus[0])
        carriers[mus[0]] = body
    else:
        for g, mu in enumerate(mus):
            _, child = sk.createWeldJointAndBodyNodePair(body)
            child.setName(f"{name}_mu{g}")
            child.setMass(1e-9 * mass)
            child.setLocalCOM([cm[0], cm[1], 0.0])
            child.setMomentOfInertia(1e-9 * inertia, 1e-9 * inertia, 1e-9 * inertia, 0, 0, 0)
            _shapes(dart, child, f"{name}_mu{g}", boxes, h, z0, mu)
            carriers[mu] = child
    body.setMass(mass)
    body.setLocalCOM([cm[0], cm[1], 0.0])
    body.setMomentOfInertia(inertia, inertia, inertia, 0.0, 0.0, 0.0)
    world.addSkeleton(sk)
    return sk, joint, carriers


def pair_frictions(asm, mu_override: float | None = None) -> dict[tuple[int, int], float]:
    """Friction coefficient of every body pair (a, b), a < b (PUSHER = -1 first): the largest
    ``mu`` of the scenario's contacts between them, the scenario's largest ``mu`` for pairs
    without a listed contact (as the MuJoCo model, build.py), or ``mu_override``."""
    mus = [c.mu for c in asm.contacts]
    default = max(mus) if mus else 0.0
    out = {}
    bodies = [PUSHER, *range(asm.n_parts)]
    for ia, a in enumerate(bodies):
        for b in bodies[ia + 1:]:
            listed = [c.mu for c in asm.contacts if {c.part, c.other} == {a, b}]
            out[(a, b)] = (mu_override if mu_override is not None
                           else max(listed) if listed else default)
    return out


def _filter_pairs(world, carriers: dict[int, dict[float, object]],
                  mu: dict[tuple[int, int], float]) -> int:
    """Blacklist every pair of carrier bodies except, for each body pair, the two copies with
    that pair's coefficient (DART takes the minimum of the two shapes' coefficients, so the
    contact gets exactly the pair's mu). Returns the number of blacklisted pairs."""
    filt = world.getConstraintSolver().getCollisionOption().collisionFilter
    n = 0
    owners = sorted(carriers)
    for ia, a in enumerate(owners):
        for b in owners[ia + 1:]:
            want = mu[(a, b)]
            for ma, ba in carriers[a].items():
                for mb, bb in carriers[b].items():
                    if not (ma == want and mb == want):
                        filt.addBodyNodePairToBlackList(ba, bb)
                        n += 1
    return n


def simulate(sm: SimModel, motion: Motion, start: np.ndarray | None = None) -> SimResult:
    """Settle, then push along ``motion`` in DART; recorded like :func:`run.simulate`
    (``start``: the parts' initial poses in the assembly frame, as there)."""
    import dartpy as dart

    cfg, asm = sm.config, sm.assembly
    ls = sm.length_scale
    h = sm.thickness
    dt = min(cfg.timestep, DART_TIMESTEP)
    world = dart.simulation.World()
    world.setGravity([0.0, 0.0, 0.0])
    world.setTimeStep(dt)
    solver = world.getConstraintSolver()
    solver.setCollisionDetector(dart.collision.DARTCollisionDetector())
    n = asm.n_parts
    mu = pair_frictions(asm, cfg.mu_override)

    def mus_of(body: int) -> list[float]:
        return sorted({v for k, v in mu.items() if body in k})

    parts = []
    carriers = {}
    for i, (p, poly) in enumerate(zip(asm.parts, sm.polygons_si, strict=True)):
        m = p.mass * sm.mass_scale
        r = p.support_radius * ls
        sk, joint, carriers[i] = _body(dart, world, f"part{i}", _boxes(poly, f"part {p.name!r}"),
                                       h, h / 2, m, m * r * r / 2, np.asarray(p.cm) * ls,
                                       mus_of(i))
        parts.append((sk, joint))
    pm = cfg.pusher_mass_ratio * sum(p.mass for p in asm.parts) * sm.mass_scale
    psk, pj, carriers[PUSHER] = _body(dart, world, "pusher",
                                      _boxes(np.asarray(asm.pusher.polygon) * ls, "the pusher"),
                                      1.2 * h, 0.7 * h, pm, pm * sm.size ** 2, (0.0, 0.0),
                                      mus_of(PUSHER))
    _filter_pairs(world, carriers, mu)
    pj.setActuatorType(dart.dynamics.ActuatorType.VELOCITY)

    fr = sm.friction
    eps = max(fr.eps, max(p.mu_support for p in asm.parts) * GRAVITY_SI * dt) if fr else 0.0

    def poses() -> np.ndarray:
        return np.array([sk.getPositions() for sk, _ in parts])

    def vels() -> np.ndarray:
        return np.array([sk.getVelocities() for sk, _ in parts])

    def apply_support() -> None:
        if fr is None:
            return
        P, V = poses(), vels()
        v = fr.point_velocities(P, V)
        c = fr.f / np.sqrt(np.einsum("ij,ij->i", v, v) + eps ** 2)
        q = fr.joint_forces(P, -c[:, None] * v, n)
        for i, (sk, _) in enumerate(parts):
            sk.setForces(q[i])

    def set_pusher(pose, vel) -> None:
        psk.setPositions(pose)
        psk.setVelocities(vel)
        psk.setCommands(vel)

    p0 = motion.pose0
    for (sk, _), q in zip(parts, start_poses(sm, p0, start), strict=True):
        sk.setPositions(q)
    set_pusher(p0, np.zeros(3))
    start = poses()
    for _ in range(int(round(cfg.settle_time / dt))):
        set_pusher(p0, np.zeros(3))
        apply_support()
        world.step()
    settled = poses()
    settle_shift = float(_vertex_shift(sm.polygons_si, settled, start).max())
    rel0 = se2.relative(p0, settled)
    every = max(1, int(round(cfg.record_dt / dt)))
    n_steps = int(math.ceil(motion.duration / dt))
    P, V = motion.sample(np.arange(n_steps + 1) * dt)
    rec_t, rec_p, rec_parts, rec_touch = [0.0], [p0.copy()], [settled], [np.ones(n, bool)]
    pen = 0.0
    stopped = False
    step = 0
    for step in range(1, n_steps + 1):
        set_pusher(P[step - 1], V[step - 1])
        apply_support()
        world.step()
        res = world.getLastCollisionResult()
        touch = np.zeros(n, dtype=bool)
        for k in range(res.getNumContacts()):
            ct = res.getContact(k)
            pen = max(pen, float(ct.penetrationDepth))
            names = {ct.collisionObject1.getShapeFrame().getName(),
                     ct.collisionObject2.getShapeFrame().getName()}
            if any(s.startswith("pusher") for s in names):
                for s in names:
                    if s.startswith("part"):
                        touch[int(s[4:].split("_")[0])] = True
        if step % every == 0 or step == n_steps:
            now = poses()
            rec_t.append(step * dt)
            rec_p.append(P[step].copy())
            rec_parts.append(now)
            rec_touch.append(touch)
            if drifted(sm, P[step], now, rel0):
                stopped = True
                break
    return recorded(sm, motion, rec_t, rec_p, rec_parts, rec_touch, penetration=pen,
                    settle_shift=settle_shift, steps=step, stopped=stopped)
