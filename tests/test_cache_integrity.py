"""Caches that can never lie (issue 12): damaged, foreign, stale, wrong or misplaced cache
entries are rebuilt (or skipped) with a one-line note, never trusted, never a hang, and never
change a label or a margin."""

from __future__ import annotations

import dataclasses
import os
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from stable_transport import cache
from stable_transport.cli import main
from stable_transport.cone import WrenchCone, wrench_cone
from stable_transport.control_set import assembly_key
from stable_transport.labels import analyze
from stable_transport.scenario import load_scenario
from stable_transport.twist import cor_twist

ROOT = Path(__file__).resolve().parents[1]
FIG9 = ROOT / "scenarios" / "paper_fig9.yaml"
CORRIDOR = ROOT / "scenarios" / "open_floor.yaml"
PNG = bytes.fromhex("89504e470d0a1a0a0000000d49484452000000010000000108060000001f15c4890000"
                    "000d49444154789c6360000002000154a24f5d0000000049454e44ae426082")
HAS_CERTIFICATE = "verification" in {f.name for f in dataclasses.fields(WrenchCone)}


@pytest.fixture
def store(tmp_path, monkeypatch):
    d = tmp_path / "cache"
    monkeypatch.setenv("STABLE_TRANSPORT_CACHE", str(d))
    return d


def _fresh(path=FIG9):
    return load_scenario(path).assembly  # a new object: no in-memory cone yet


def _load_cone(assembly):
    notes: list[str] = []
    with cache.notes_to(notes.append):
        cone = cache.cached_wrench_cone(assembly)
    return cone, notes


@pytest.fixture(scope="module")
def fig9_reference():
    a = _fresh()
    cone = wrench_cone(a)
    rng = np.random.default_rng(9)
    twists = np.vstack([cor_twist([1200.0, -600.0], -1),
                        cor_twist(rng.uniform(-1500, 1500, (40, 2)), rng.choice([-1.0, 1.0], 40))])
    res = analyze(a, twists)
    return cone, twists, res.labels, res.margin


def _same_cone(a: WrenchCone, b: WrenchCone) -> bool:
    return all(np.array_equal(getattr(a, f.name), getattr(b, f.name))
               if isinstance(getattr(a, f.name), np.ndarray) else getattr(a, f.name) == getattr(
                   b, f.name) for f in dataclasses.fields(WrenchCone))


def _entry_file(store: Path, assembly) -> Path:
    return cache.entry_path(cache.CONE_KIND, assembly_key(assembly), cache.CONE_VERSION, store)


def _write_cone_entry(store, assembly, cone) -> Path:
    f = _entry_file(store, assembly)
    f.parent.mkdir(parents=True, exist_ok=True)
    f.write_bytes(cache.encode_entry(cache.dataclass_entry(cone), kind=cache.CONE_KIND,
                                     key=assembly_key(assembly), version=cache.CONE_VERSION))
    return f


def test_clean_entry_round_trips_and_is_not_recomputed(store, fig9_reference, monkeypatch):
    cone, twists, labels, margins = fig9_reference
    first, notes = _load_cone(_fresh())
    assert notes == [] and _entry_file(store, _fresh()).is_file()
    monkeypatch.setattr(cache, "wrench_cone", lambda *a, **k: pytest.fail("recomputed"))
    again, notes = _load_cone(_fresh())
    assert notes == [] and _same_cone(again, cone)
    assert list(store.glob(".*.tmp")) == []


def test_damaged_bytes_never_change_a_label(store, fig9_reference):
    """Truncations at many offsets and byte flips all over the file: each load either gives
    back exactly the true cone (a flip in bytes that carry no content) or rebuilds it with one
    note; labels and margins of 41 twists equal the clean run's."""
    cone, twists, labels, margins = fig9_reference
    _load_cone(_fresh())
    f = _entry_file(store, _fresh())
    good = f.read_bytes()
    rng = np.random.default_rng(12)
    cuts = sorted({0, 1, 2, len(good) - 1, len(good) // 2,
                   *rng.integers(3, len(good) - 1, 16).tolist()})
    flips = sorted(set(rng.integers(0, len(good), 30).tolist()))
    damaged = [good[:n] for n in cuts] + [
        good[:i] + bytes([good[i] ^ (1 << int(rng.integers(8)))]) + good[i + 1:] for i in flips]
    rebuilt = 0
    for k, data in enumerate(damaged):
        f.write_bytes(data)
        a = _fresh()
        got, notes = _load_cone(a)
        assert _same_cone(got, cone), f"damage #{k} changed the cone"
        assert len(notes) <= 1 and all("\n" not in n for n in notes)
        rebuilt += bool(notes)
        if k % 10 == 0:
            res = analyze(a, twists)
            np.testing.assert_array_equal(res.labels, labels)
            np.testing.assert_array_equal(res.margin, margins)
        assert f.read_bytes() == good or notes == []  # a rebuilt entry is written back
    assert rebuilt >= len(cuts)  # every truncation is noticed


def _forge(cone, **change):
    return dataclasses.replace(cone, **change)


@pytest.mark.parametrize("damage", [
    "negated normals", "nan in A", "A wrong width", "G transposed", "T 2x2", "no facets",
    "other part count", "other assembly's cone", "facet not tight",
])
def test_well_formed_but_wrong_cones_are_rejected(store, fig9_reference, damage):
    """Entries with a valid checksum whose content is wrong: the load-time check rejects them
    (the COR (1200, -600) cw keeps label P and margin 0.46)."""
    cone, twists, labels, margins = fig9_reference
    from stable_transport.examples import block_stack

    other = wrench_cone(block_stack(3))
    A = cone.A
    rot = np.roll(A, 1, axis=1)
    forged = {
        "negated normals": _forge(cone, A=-A),
        "nan in A": _forge(cone, A=np.where(np.arange(A.size).reshape(A.shape) == 5, np.nan, A)),
        "A wrong width": _forge(cone, A=A[:, :-1]),
        "G transposed": _forge(cone, G=cone.G.T.copy()),
        "T 2x2": _forge(cone, T=np.eye(2)),
        "no facets": _forge(cone, A=None),
        "other part count": _forge(cone, n_parts=2),
        "other assembly's cone": other,
        "facet not tight": _forge(cone, A=(rot - 10) / np.linalg.norm(rot - 10, axis=1,
                                                                     keepdims=True)),
    }[damage]
    a = _fresh()
    _write_cone_entry(store, a, forged)
    got, notes = _load_cone(a)
    assert len(notes) == 1 and "discarded" in notes[0], notes
    assert _same_cone(got, cone)
    res = analyze(a, twists[:1])
    assert res.labels[0] == labels[0] == "P"
    assert res.margin[0] == pytest.approx(0.4634, abs=1e-3)


@pytest.mark.xfail(not HAS_CERTIFICATE, strict=True,
                   reason="needs check_cone's completeness certificate (facets branch): a "
                          "well-formed subset of the facets passes every other cheap check")
def test_three_of_86_facets_with_a_valid_checksum(store, fig9_reference, capsys):
    """The issue's acceptance case through the CLI: a cone entry holding 3 of the 86 facets
    must not turn COR (1200, -600) cw into P with margin 1.04 (the true margin is 0.46)."""
    cone = fig9_reference[0]
    assert cone.n_facets == 86
    _write_cone_entry(store, _fresh(), _forge(cone, A=cone.A[:3]))
    rc = main(["classify", str(FIG9), "--cor", "1200", "-600", "--sense", "cw", "--json"])
    out = capsys.readouterr().out
    assert rc == 0 and '"margin": 0.46' in out


def test_three_of_86_facets_from_a_partial_write(store, fig9_reference, capsys):
    """The same 3-facet cone as a partial write or a disk error leaves it (the checksum is the
    full cone's, or the file is an older version's plain npz): rebuilt, margin 0.46; and with
    negated normals the twist does not become I."""
    cone = fig9_reference[0]
    a = _fresh()
    f = _write_cone_entry(store, a, cone)
    good = f.read_bytes()
    import io
    import zipfile

    def tampered(A):
        src = zipfile.ZipFile(io.BytesIO(good))
        out = io.BytesIO()
        with zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as zf:
            for info in src.infolist():
                data = src.read(info.filename)
                if info.filename == "A.npy":
                    buf = io.BytesIO()
                    np.save(buf, A)
                    data = buf.getvalue()
                zf.writestr(info, data)
        return out.getvalue()

    for data in (tampered(cone.A[:3]), tampered(-cone.A)):
        f.write_bytes(data)
        rc = main(["classify", str(FIG9), "--cor", "1200", "-600", "--sense", "cw", "--json"])
        cap = capsys.readouterr()
        assert rc == 0 and '"label": "P"' in cap.out and '"margin": 0.46' in cap.out
        assert cap.err.count("\n") == 1 and "checksum" in cap.err and "Traceback" not in cap.err
    buf = io.BytesIO()  # what version 1 of the cache wrote: a plain npz, no header
    np.savez(buf, T=cone.T, G=cone.G, U=cone.U, N=cone.N, A=cone.A[:3])
    f.write_bytes(buf.getvalue())
    rc = main(["classify", str(FIG9), "--cor", "1200", "-600", "--sense", "cw", "--json"])
    cap = capsys.readouterr()
    assert rc == 0 and '"margin": 0.46' in cap.out and "older version" in cap.err


@pytest.mark.parametrize("kind", ["empty", "png", "text", "old npz", "zip bomb", "stale fields",
                                  "foreign class", "directory", "fifo", "dev zero", "loop"])
def test_foreign_things_in_the_entrys_place(store, fig9_reference, kind):
    """Empty, foreign (a PNG renamed), compressed or stale files are rebuilt; a directory, FIFO,
    device or symlink loop is skipped without blocking; the command goes on either way."""
    cone = fig9_reference[0]
    a = _fresh()
    f = _entry_file(store, a)
    store.mkdir(parents=True, exist_ok=True)
    entry = cache.dataclass_entry(cone)
    key = assembly_key(a)
    if kind == "empty":
        f.write_bytes(b"")
    elif kind == "png":
        f.write_bytes(PNG)
    elif kind == "text":
        f.write_text("\u00e9" * 100)
    elif kind == "old npz":
        np.savez(f, T=cone.T, G=cone.G, U=cone.U, N=cone.N, A=cone.A)
    elif kind == "zip bomb":
        import zipfile

        with zipfile.ZipFile(f, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("header.json", "{}")
            zf.writestr("A.npy", b"\0" * 10_000_000)
    elif kind == "stale fields":
        meta = dict(entry.meta, fields={**entry.meta["fields"], "verification": {"value": 1}})
        f.write_bytes(cache.encode_entry(cache.Entry(entry.arrays, meta), kind="cone", key=key,
                                         version=cache.CONE_VERSION))
    elif kind == "foreign class":
        meta = dict(entry.meta, **{"class": "os:path"})
        f.write_bytes(cache.encode_entry(cache.Entry(entry.arrays, meta), kind="cone", key=key,
                                         version=cache.CONE_VERSION))
    elif kind == "directory":
        f.mkdir()
    elif kind == "fifo":
        os.mkfifo(f)
    elif kind == "dev zero":
        f.symlink_to("/dev/zero")
    elif kind == "loop":
        f.symlink_to(f)
    got, notes = _load_cone(a)
    assert _same_cone(got, cone)
    assert len(notes) >= 1 and all("\n" not in n for n in notes)
    if kind in ("directory", "fifo", "dev zero", "loop"):
        assert f.is_symlink() or not stat.S_ISREG(os.lstat(f).st_mode)  # left alone
    else:
        again, notes = _load_cone(_fresh())  # rebuilt and written back: clean now
        assert notes == [] and _same_cone(again, cone)


def test_unusable_cache_directory_runs_uncached(tmp_path, monkeypatch, capsys):
    """A cache path that is a file, lies under a file, or cannot be searched or written: the
    command runs uncached with a one-line note (exit 0, the same label)."""
    blocker = tmp_path / "file"
    blocker.write_text("x")
    argv = ["classify", str(FIG9), "--cor", "1200", "-600", "--sense", "cw"]
    for where in (blocker, blocker / "cache"):
        monkeypatch.setenv("STABLE_TRANSPORT_CACHE", str(where))
        assert main(argv) == 0
        out, err = capsys.readouterr()
        assert out == "P\n" and err.count("\n") == 1 and "without the cache" in err
    locked = tmp_path / "locked"
    locked.mkdir()
    monkeypatch.setenv("STABLE_TRANSPORT_CACHE", str(locked))
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, m, **k: False if Path(p) == locked
                        else real_access(p, m, **k))  # as if chmod 000 (root ignores modes)
    assert main(argv) == 0
    out, err = capsys.readouterr()
    assert out == "P\n" and err.count("\n") == 1 and "cannot be searched" in err


@pytest.mark.skipif(os.geteuid() == 0, reason="root ignores directory permissions")
def test_cache_directory_without_permissions(tmp_path, monkeypatch, capsys):
    d = tmp_path / "c"
    d.mkdir()
    monkeypatch.setenv("STABLE_TRANSPORT_CACHE", str(d))
    argv = ["classify", str(FIG9), "--cor", "1200", "-600", "--sense", "cw"]
    for mode in (0o000, 0o500, 0o300):
        d.chmod(mode)
        try:
            assert main(argv) == 0
        finally:
            d.chmod(0o700)
        out, err = capsys.readouterr()
        assert out == "P\n" and err.count("\n") <= 1 and "Traceback" not in err


def test_default_directory_is_the_platform_cache(monkeypatch):
    import platformdirs

    monkeypatch.delenv("STABLE_TRANSPORT_CACHE", raising=False)
    assert cache.cache_dir() == Path(platformdirs.user_cache_dir("stable-transport",
                                                                  appauthor=False))
    monkeypatch.setenv("STABLE_TRANSPORT_CACHE", "/some/where")
    assert cache.cache_dir() == Path("/some/where")


_WRITER = textwrap.dedent("""
    import sys
    from stable_transport import cache
    from stable_transport.cone import wrench_cone
    from stable_transport.control_set import assembly_key
    from stable_transport.scenario import load_scenario
    a = load_scenario(sys.argv[1]).assembly
    cone = wrench_cone(a)
    key = assembly_key(a)
    bad = 0
    for i in range(int(sys.argv[2])):
        note = cache.store_object(cone, kind="cone", key=key, version=cache.CONE_VERSION)
        assert note is None, note
        got, note = cache.load_object("cone", key, cache.CONE_VERSION, type(cone),
                                      lambda c: cache.cone_problem(c, a))
        bad += got is None
    print(bad)
""")


def test_two_processes_writing_the_same_entry(store):
    """Two processes write and re-read the same entry 40 times each, at the same time: every
    read is a complete valid entry, both succeed, and no temporary file is left."""
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    procs = [subprocess.Popen([sys.executable, "-c", _WRITER, str(FIG9), "40"], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    results = [p.communicate(timeout=120) for p in procs]
    for p, (out, err) in zip(procs, results, strict=True):
        assert p.returncode == 0, err
        assert out.strip() == "0"  # no read saw a half-written or clobbered entry
    assert [p.name for p in store.iterdir()] == [_entry_file(store, _fresh()).name]
    got, notes = _load_cone(_fresh())
    assert notes == []


# --- control sets ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def corridor_cs():
    s = load_scenario(CORRIDOR)
    from stable_transport.control_set import build_control_set

    cs = build_control_set(s.assembly, speed_linear=1.0, speed_angular=1.0,
                           min_margin=s.planning.min_margin)
    return s, cs


def _cs_file(store, s):
    key = f"{s.content_hash}-m{s.planning.min_margin!r}"
    return cache.entry_path(cache.CONTROL_SET_KIND, key, "cs1", store), key


def _load_cs(s, cs_true, monkeypatch):
    import stable_transport.planners.plan as plan_mod
    from stable_transport import control_set as csm

    monkeypatch.setattr(csm, "build_control_set", lambda *a, **k: cs_true)  # a fast rebuild
    notes: list[str] = []
    with cache.notes_to(notes.append):
        got = plan_mod.cached_control_set(s.assembly, 1.0, 1.0, s.content_hash,
                                          min_margin=s.planning.min_margin)
    return got, notes


def _same_cs(a, b) -> bool:
    return cache.dataclass_entry(a).meta == cache.dataclass_entry(b).meta and all(
        np.array_equal(x, cache.dataclass_entry(b).arrays[k])
        for k, x in cache.dataclass_entry(a).arrays.items())


def test_control_set_round_trip_and_damaged_bytes(store, corridor_cs, monkeypatch):
    s, cs = corridor_cs
    got, notes = _load_cs(s, cs, monkeypatch)
    assert notes == [] and _same_cs(got, cs)
    f, _ = _cs_file(store, s)
    good = f.read_bytes()
    rng = np.random.default_rng(4)
    cases = [good[:n] for n in rng.integers(0, len(good), 12)] + [
        good[:i] + bytes([good[i] ^ 0x20]) + good[i + 1:] for i in rng.integers(0, len(good), 20)]
    for data in cases + [b"", PNG]:
        f.write_bytes(data)
        got, notes = _load_cs(s, cs, monkeypatch)
        assert _same_cs(got, cs) and len(notes) <= 1


@pytest.mark.parametrize("damage", [
    "off the sphere", "not convex", "centre outside", "kind", "translation kind", "flags",
    "margin below", "nan", "wrong generators", "not P for this assembly", "coverage",
])
def test_well_formed_but_wrong_control_sets_are_rejected(store, corridor_cs, monkeypatch,
                                                         damage):
    """Control-set entries with a valid checksum and wrong content: the structural checks or
    the re-labelled generators reject them and the true set is rebuilt."""
    s, cs = corridor_cs
    p, g = cs.polygon, cs.generators
    bad = {
        "off the sphere": dict(generators=g * 1.5),
        "not convex": dict(polygon=p[[0, 2, 1, *range(3, len(p))]]),
        "centre outside": dict(polygon=p + 10 * np.abs(p).max()),
        "kind": dict(kind="spiral"),
        "translation kind": dict(translation_kind="empty"),
        "flags": dict(reverse=1),
        "margin below": dict(certified_margin=0.01),
        "nan": dict(basis=np.full((3, 3), np.nan)),
        "wrong generators": dict(generators=np.roll(g, 1, axis=0)),
        "not P for this assembly": dict(polygon=p * 3, generators=cs.chart_to_twist(p * 3)),
        "coverage": dict(coverage=1.5),
    }[damage]
    f, key = _cs_file(store, s)
    f.parent.mkdir(parents=True, exist_ok=True)
    f.write_bytes(cache.encode_entry(cache.dataclass_entry(dataclasses.replace(cs, **bad)),
                                     kind=cache.CONTROL_SET_KIND, key=key, version="cs1"))
    got, notes = _load_cs(s, cs, monkeypatch)
    assert len(notes) == 1 and "discarded" in notes[0], notes
    assert _same_cs(got, cs)


def test_damaged_control_set_never_changes_a_plan_certificate(store, corridor_cs):
    """A damaged entry is rebuilt, so the certified path's labels and margins are those of a
    clean-cache run (the planner re-labels every segment in any case)."""
    import stable_transport.planners.plan as plan_mod

    s, _ = corridor_cs
    clean = plan_mod.plan(s, time_limit=60, seed=1, steps=1000)
    f = next(store.glob("control_set-*"))
    data = f.read_bytes()
    f.write_bytes(data[: len(data) // 2])
    again = plan_mod.plan(load_scenario(CORRIDOR), time_limit=60, seed=1,
                          steps=1000)
    np.testing.assert_array_equal(clean.trajectory.labels, again.trajectory.labels)
    np.testing.assert_array_equal(clean.trajectory.margins, again.trajectory.margins)
    np.testing.assert_array_equal(clean.trajectory.twists, again.trajectory.twists)
