"""On-disk caches of derived data that can never lie (I/O layer; mechanics stays pure).

The directory is ``$STABLE_TRANSPORT_CACHE`` or ``platformdirs.user_cache_dir("stable-transport")``
(``~/.cache/stable-transport`` on Linux). One entry is one file, a zip of ``.npy`` arrays (an
``.npz`` numpy can open) plus ``header.json``:

* the header names the entry's *kind* (``cone``, ``control_set``), its format *version*, the full
  content *key* of the assembly it was computed for, the non-array data (``meta``) and a sha256
  *checksum* over all of that and every array's bytes;
* it is written to a unique temporary file beside the target (``mkstemp``), flushed to disk and
  renamed over the target (``os.replace``): two processes or Dask workers writing the same entry
  at once each rename a complete file, and a reader sees the old file or a new one, never half;
* on reading, the file is opened without blocking (``O_NONBLOCK``) and used only when ``fstat``
  says it is a regular file no larger than :data:`~stable_transport.limits.MAX_CACHE_BYTES` (a
  FIFO, directory or device in its place is skipped, never waited on); then the header, the
  checksum and a cheap validity check of the decoded object must all pass. Anything else is
  discarded and rebuilt.

Objects are stored generically by their dataclass fields (numpy arrays in the zip, everything
else as JSON in the header), so an entry written for a dataclass with other fields is stale.
A cache directory that cannot be searched or written makes the run go on uncached.

Nothing here prints: problems are *notes* (one line each) passed to the reporter installed with
:func:`notes_to` (the CLI prints them on stderr), or returned by :func:`read_entry` /
:func:`write_entry`.
"""

from __future__ import annotations

import contextlib
import contextvars
import dataclasses
import hashlib
import importlib
import io
import json
import math
import os
import stat
import tempfile
import time
import zipfile
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from . import cone as cone_module
from . import limits
from .cone import WrenchCone, check_cone, wrench_cone
from .control_set import ControlSet
from .errors import StableTransportError
from .model import Assembly, assembly_key

FORMAT = "stable-transport-cache/2"
"""Layout of an entry file (this module); part of every checksum."""
CONE_KIND, CONE_VERSION = "cone", "5"  # 5: verified exact facets (4: CM moments)
"""Entry kind and version of wrench cones (bump the version when the cone's meaning changes)."""
CONTROL_SET_KIND = "control_set"
HEADER = "header.json"
STALE_TEMP_SECONDS = 3600.0
"""Temporary files older than this (left by a killed writer) are removed on the next write."""
TIGHT_TOL = 1e-6
"""A facet is tight at a generator when ``a . g >= -TIGHT_TOL`` (unit vectors)."""

Report = Callable[[str], None]
_REPORT: contextvars.ContextVar[Report | None] = contextvars.ContextVar(
    "stable_transport_cache_report", default=None)


# --------------------------------------------------------------------------- notes


@contextlib.contextmanager
def notes_to(report: Report | None) -> Iterator[None]:
    """Pass every cache note (one line, no ``note:`` prefix) to ``report`` inside the block."""
    token = _REPORT.set(report)
    try:
        yield
    finally:
        _REPORT.reset(token)


def _note(message: str | None) -> None:
    report = _REPORT.get()
    if message and report is not None:
        report(message)


# --------------------------------------------------------------------------- the directory


def cache_dir() -> Path:
    """``$STABLE_TRANSPORT_CACHE`` if set (and not empty), else the user cache directory."""
    env = os.environ.get("STABLE_TRANSPORT_CACHE")
    if env:
        return Path(env)
    import platformdirs

    return Path(platformdirs.user_cache_dir("stable-transport", appauthor=False))


def _directory(write: bool) -> tuple[Path | None, str | None]:
    """The cache directory if it can be used (created when writing), else None and a note."""
    d = cache_dir()
    try:
        if write and not d.exists():
            d.mkdir(parents=True, exist_ok=True)
        st = os.stat(d)
    except FileNotFoundError:
        return None, None  # nothing cached yet (reading)
    except OSError as exc:
        return None, (f"cache directory {d} cannot be used ({exc.strerror or exc}); running "
                      "without the cache")
    if not stat.S_ISDIR(st.st_mode):
        return None, f"cache {d} is not a directory; running without the cache"
    need = os.R_OK | os.X_OK | (os.W_OK if write else 0)
    if not os.access(d, need):
        what = "searched" if not os.access(d, os.X_OK) else (
            "read" if not os.access(d, os.R_OK) else "written")
        return None, (f"cache directory {d} cannot be {what} (permission denied); running "
                      "without the cache" + ("" if what != "written" else " for new entries"))
    return d, None


def entry_path(kind: str, key: str, version: str, directory: Path | None = None) -> Path:
    """``<cache>/<kind>-<version>-<sha256(key)[:40]>.npz``."""
    digest = hashlib.sha256(key.encode()).hexdigest()[:40]
    return (directory or cache_dir()) / f"{kind}-{version}-{digest}.npz"


# --------------------------------------------------------------------------- entry files


@dataclasses.dataclass(frozen=True)
class Entry:
    """The decoded content of an entry file: arrays and JSON metadata."""

    arrays: dict
    meta: dict


def _checksum(header: dict, raw: dict[str, bytes]) -> str:
    h = hashlib.sha256()
    fields = {k: header[k] for k in ("format", "kind", "version", "key", "meta", "arrays")}
    h.update(json.dumps(fields, sort_keys=True, separators=(",", ":")).encode())
    for name in sorted(raw):
        h.update(b"\0" + name.encode() + b"\0" + str(len(raw[name])).encode() + b"\0")
        h.update(raw[name])
    return h.hexdigest()


def encode_entry(entry: Entry, *, kind: str, key: str, version: str) -> bytes:
    """The bytes of an entry file (module docstring)."""
    raw = {}
    for name, a in sorted(entry.arrays.items()):
        buf = io.BytesIO()
        np.lib.format.write_array(buf, np.ascontiguousarray(a), allow_pickle=False)
        raw[name] = buf.getvalue()
    header = {"format": FORMAT, "kind": kind, "version": version, "key": key,
              "meta": entry.meta, "arrays": sorted(raw)}
    header["checksum"] = _checksum(header, raw)
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as zf:
        stamp = (1980, 1, 1, 0, 0, 0)  # byte-identical files for identical content
        zf.writestr(zipfile.ZipInfo(HEADER, stamp), json.dumps(header, sort_keys=True))
        for name in sorted(raw):
            zf.writestr(zipfile.ZipInfo(name + ".npy", stamp), raw[name])
    return out.getvalue()


def decode_entry(data: bytes, *, kind: str, key: str, version: str
                 ) -> tuple[Entry | None, str | None]:
    """(entry, None), or (None, why it cannot be used) for any other bytes."""
    try:
        zf = zipfile.ZipFile(io.BytesIO(data))
        infos = zf.infolist()
        if any(i.compress_type != zipfile.ZIP_STORED or i.file_size > len(data) for i in infos):
            return None, "not an entry file (compressed or inconsistent zip members)"
        names = {i.filename for i in infos}
        if HEADER not in names:
            return None, "no header (an older version's file, or a foreign one)"
        header = json.loads(zf.read(HEADER).decode("utf-8"))
        if not isinstance(header, dict) or header.get("format") != FORMAT:
            return None, "another file format (an older or newer version's file)"
        for field, want in (("kind", kind), ("version", version), ("key", key)):
            if header.get(field) != want:
                what = "another assembly" if field == "key" else f"another {field}"
                return None, f"written for {what}"
        arrays = header.get("arrays")
        if (not isinstance(arrays, list) or not all(isinstance(n, str) for n in arrays)
                or names != {HEADER, *(n + ".npy" for n in arrays)}
                or not isinstance(header.get("meta"), dict)):
            return None, "inconsistent header"
        raw = {n: zf.read(n + ".npy") for n in arrays}  # zipfile checks each CRC-32
        if header.get("checksum") != _checksum(header, raw):
            return None, "checksum mismatch (a damaged or partially written file)"
        out = {}
        for n, b in raw.items():
            a = np.load(io.BytesIO(b), allow_pickle=False)
            if not isinstance(a, np.ndarray) or a.dtype.kind not in "biuf":
                return None, f"array {n!r} is not numeric"
            a.setflags(write=False)
            out[n] = a
        return Entry(out, header["meta"]), None
    except Exception as exc:  # noqa: BLE001 - untrusted bytes: any failure means "rebuild"
        return None, f"unreadable ({type(exc).__name__}: a damaged, truncated or foreign file)"


def _read_regular(path: Path) -> tuple[bytes | None, str | None]:
    """The file's bytes if it is a regular file within the size limit; never blocks."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        return None, None
    except OSError as exc:
        return None, f"cannot be opened ({exc.strerror or exc}); not used"
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            return None, ("is not a regular file (a FIFO, directory or device?); skipped: not "
                          "read, not replaced")
        if st.st_size > limits.MAX_CACHE_BYTES:
            return None, (f"is larger than {limits.MAX_CACHE_BYTES} bytes "
                          "(limits.MAX_CACHE_BYTES); not used")
        chunks, left = [], st.st_size
        while left > 0:
            b = os.read(fd, min(left, 1 << 24))
            if not b:
                break
            chunks.append(b)
            left -= len(b)
        return b"".join(chunks), None
    except OSError as exc:
        return None, f"cannot be read ({exc.strerror or exc}); not used"
    finally:
        os.close(fd)


def read_entry(kind: str, key: str, version: str) -> tuple[Entry | None, str | None, Path | None]:
    """(entry, note, path): the entry when a valid file is cached; a note when the directory
    or a file there cannot be used (the caller rebuilds); path None when uncached."""
    d, note = _directory(write=False)
    if d is None:
        return None, note, None
    path = entry_path(kind, key, version, d)
    data, why = _read_regular(path)
    if data is None:
        return None, (f"cache entry {path} {why}" if why else None), path
    entry, why = decode_entry(data, kind=kind, key=key, version=version)
    if entry is None:
        return None, f"cache entry {path} was discarded: {why}; rebuilding it", path
    return entry, None, path


def write_entry(entry: Entry, *, kind: str, key: str, version: str) -> str | None:
    """Write an entry atomically (module docstring); a note when it could not be written."""
    d, note = _directory(write=True)
    if d is None:
        return note
    path = entry_path(kind, key, version, d)
    try:
        if path.is_symlink() or (path.exists() and not path.is_file()):
            return None  # not ours to replace (the read already said it was skipped)
        data = encode_entry(entry, kind=kind, key=key, version=version)
        _atomic_write(path, data)
    except OSError as exc:
        return f"cache entry {path} could not be written ({exc.strerror or exc})"
    _remove_stale_temporaries(d)
    return None


def _atomic_write(path: Path, data: bytes) -> None:
    from .outputs import signals_blocked

    tmp = None
    try:
        with signals_blocked():  # a signal cannot land between creating and naming the file
            fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        tmp = None
    finally:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


def _remove_stale_temporaries(d: Path) -> None:
    now = time.time()
    for p in d.glob(".*.tmp"):
        with contextlib.suppress(OSError):
            if now - p.lstat().st_mtime > STALE_TEMP_SECONDS:
                p.unlink()


# --------------------------------------------------------------------------- dataclasses


class _Stale(Exception):
    """An entry whose stored object does not match this version's classes."""


_IMPORTABLE = ("stable_transport",)


def _enc(v, path: str, arrays: dict):
    if isinstance(v, np.ndarray):
        arrays[path] = v
        return {"array": path}
    if isinstance(v, np.generic):
        v = v.item()
    if v is None or isinstance(v, (bool, int, float, str)):
        return {"value": v}
    if isinstance(v, (tuple, list)):
        return {type(v).__name__: [_enc(x, f"{path}.{i}", arrays) for i, x in enumerate(v)]}
    if isinstance(v, dict) and all(isinstance(k, str) for k in v):
        return {"dict": {k: _enc(x, f"{path}.{k}", arrays) for k, x in v.items()}}
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return {"dataclass": f"{type(v).__module__}:{type(v).__qualname__}",
                "fields": {f.name: _enc(getattr(v, f.name), f"{path}.{f.name}", arrays)
                           for f in dataclasses.fields(v)}}
    raise TypeError(f"field {path} of type {type(v).__name__} cannot be cached")


def _class(spec: str) -> type:
    module, _, qualname = spec.partition(":")
    if module.split(".")[0] not in _IMPORTABLE:
        raise _Stale(f"class {spec} is not ours")
    try:
        obj = importlib.import_module(module)
        for part in qualname.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError):
        raise _Stale(f"class {spec} no longer exists") from None
    if not (isinstance(obj, type) and dataclasses.is_dataclass(obj)):
        raise _Stale(f"{spec} is not a dataclass")
    return obj


def _build_dataclass(cls: type, stored: dict, arrays: dict):
    fields = dataclasses.fields(cls)
    if not isinstance(stored, dict) or set(stored) != {f.name for f in fields}:
        raise _Stale(f"its fields differ from this version's {cls.__name__}")
    values = {f.name: _dec(stored[f.name], arrays) for f in fields}
    obj = cls(**{f.name: values[f.name] for f in fields if f.init})
    for f in fields:
        if not f.init:
            object.__setattr__(obj, f.name, values[f.name])
    return obj


def _dec(spec, arrays: dict):
    if not isinstance(spec, dict) or len(spec) not in (1, 2):
        raise _Stale("malformed field")
    if "array" in spec:
        return arrays[spec["array"]]
    if "value" in spec:
        return spec["value"]
    if "tuple" in spec:
        return tuple(_dec(x, arrays) for x in spec["tuple"])
    if "list" in spec:
        return [_dec(x, arrays) for x in spec["list"]]
    if "dict" in spec:
        return {k: _dec(x, arrays) for k, x in spec["dict"].items()}
    if "dataclass" in spec:
        return _build_dataclass(_class(spec["dataclass"]), spec.get("fields"), arrays)
    raise _Stale("malformed field")


def dataclass_entry(obj) -> Entry:
    """An entry holding every dataclass field of ``obj`` (TypeError if one cannot be stored)."""
    arrays: dict = {}
    meta = {"class": f"{type(obj).__module__}:{type(obj).__qualname__}",
            "fields": {f.name: _enc(getattr(obj, f.name), f.name, arrays)
                       for f in dataclasses.fields(obj)}}
    return Entry(arrays, meta)


def entry_dataclass(entry: Entry, cls: type):
    """The ``cls`` instance an entry holds; raises ``_Stale`` if it holds anything else."""
    if entry.meta.get("class") != f"{cls.__module__}:{cls.__qualname__}":
        raise _Stale(f"it holds a {entry.meta.get('class')}, not a {cls.__name__}")
    used: set = set()

    class _Tracked(dict):
        def __getitem__(self, k):
            used.add(k)
            return super().__getitem__(k)

    try:
        obj = _build_dataclass(cls, entry.meta.get("fields"), _Tracked(entry.arrays))
    except _Stale:
        raise
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise _Stale(f"its fields do not build a {cls.__name__} ({type(exc).__name__})") from None
    if used != set(entry.arrays):
        raise _Stale("it holds arrays this version does not know")
    return obj


def load_object(kind: str, key: str, version: str, cls: type,
                check: Callable[[object], str | None]) -> tuple[object | None, str | None]:
    """A cached ``cls`` that passes ``check`` (which returns a reason or None), else (None,
    note). The note says why an existing file was not used."""
    entry, note, path = read_entry(kind, key, version)
    if entry is None:
        return None, note
    try:
        obj = entry_dataclass(entry, cls)
        why = check(obj)
    except _Stale as exc:
        why = f"stale: {exc}"
    except Exception as exc:  # noqa: BLE001 - a check tripping over damaged data: rebuild
        why = f"failed its check ({type(exc).__name__}: {exc})"
    if why:
        return None, f"cache entry {path} was discarded ({why}); rebuilding it"
    return obj, None


def store_object(obj, *, kind: str, key: str, version: str) -> str | None:
    """Cache a dataclass instance; a note when it could not be."""
    try:
        entry = dataclass_entry(obj)
    except TypeError as exc:
        return f"not cached: {exc}"
    return write_entry(entry, kind=kind, key=key, version=version)


# --------------------------------------------------------------------------- wrench cones


def cone_problem(cone: WrenchCone, assembly: Assembly, *, prove: bool = True) -> str | None:
    """Why a cached cone is not this assembly's wrench cone, or None: the part count, ``T``,
    ``G`` and the dimension of lin(K) must equal a fresh (cheap, facet-free) computation; then
    :func:`stable_transport.cone.check_cone` (shapes, finite numbers, bases, generators on the
    closed side of every facet, and whatever else it certifies); and every facet must be tight
    at no fewer than ``dim - 1`` generators (a facet, not just a valid inequality); and with
    ``prove`` (every load) :func:`stable_transport.cone.prove_facets`: the exact engine's
    facets, recomputed from the contacts, must be the loaded list (issue 20, High-1)."""
    if not isinstance(cone, WrenchCone):
        return "not a wrench cone"
    if cone.n_parts != assembly.n_parts:
        return f"it has {cone.n_parts} parts, the assembly {assembly.n_parts}"
    if cone.A is None:
        return "it has no facets"
    base = cone_module.wrench_cone(assembly, facets=False)  # T, G, U, N: no double description
    for name in ("T", "G", "U"):
        a, b = getattr(cone, name), getattr(base, name)
        if not isinstance(a, np.ndarray) or a.shape != b.shape:
            return f"{name} has the wrong shape"
        scale = float(np.abs(b).max(initial=0.0))
        if name != "U" and not np.allclose(a, b, rtol=1e-9, atol=1e-12 * scale):
            return f"{name} differs from this assembly's (computed for another assembly?)"
    why = check_cone(cone)
    if why:
        return why
    k = cone.U.shape[1]
    if len(cone.A) and k > 1:
        tight = (cone.A @ (cone.U.T @ cone.G)) >= -TIGHT_TOL
        if np.any(tight.sum(axis=1) < k - 1):
            return "a facet normal touches fewer than dim - 1 generators"
    # Proven, not trusted (issue 20, High-1): the facets recomputed exactly from the contacts
    # must be the loaded ones (a forger can recompute the digest and checksum).
    return cone_module.prove_facets(cone, assembly) if prove else None


def cached_wrench_cone(assembly: Assembly) -> WrenchCone:
    """The assembly's wrench cone with facets, from disk when an earlier run computed it (the
    double description of an 8-part assembly takes up to a minute; reading it, milliseconds).
    The cone is also put in the assembly's in-memory cache, where the classifier finds it.
    A missing, damaged, stale or wrong entry is rebuilt; notes go to :func:`notes_to`."""
    mem = ("wrench_cone", True)
    if mem in assembly._cache:
        return assembly._cache[mem]
    key = assembly_key(assembly)
    cone, note = load_object(CONE_KIND, key, CONE_VERSION, WrenchCone,
                             lambda c: cone_problem(c, assembly))
    _note(note)
    if cone is not None:
        assembly._cache[mem] = cone
        return cone
    cone = wrench_cone(assembly)
    # a timed-out double description is not worth keeping, nor a cone failing its own check
    if cone.A is not None and cone_problem(cone, assembly, prove=False) is None:
        _note(store_object(cone, kind=CONE_KIND, key=key, version=CONE_VERSION))
    return cone


# --------------------------------------------------------------------------- control sets

_TRANSLATION_KINDS = ("antipodal", "arc", "full")


def _finite(a, shape=None) -> bool:
    return (isinstance(a, np.ndarray) and a.dtype.kind in "biuf" and bool(np.all(np.isfinite(a)))
            and (shape is None or a.shape == shape))


def control_set_problem(cs: ControlSet, min_margin: float, margins=None) -> str | None:
    """Why a cached control set cannot be used, or None. Checked: ``kind`` and
    ``translation_kind`` are known names, ``reverse`` a boolean; generators finite, unit on the
    velocity sphere ``vx^2 + vy^2 + (l w)^2 = 1``; ``center`` a unit translation equal to the
    first basis row; ``basis`` orthonormal; for a cone, ``polygon`` convex, counter-clockwise,
    strictly containing 0, with the generators equal to its chart images; for a line, its
    generators ``+d`` (and ``-d`` with reverse); numbers finite and in range, the certified
    margin at least ``min_margin``; and, when ``margins`` (twists -> margins) is given, the
    generators, the centre and (with reverse) the negated generators re-labelled now keep
    ``min_margin`` (the planner re-labels every planned segment anyway)."""
    if not isinstance(cs, ControlSet):
        return "not a control set"
    if cs.kind not in ("cone", "line") or cs.translation_kind not in _TRANSLATION_KINDS:
        return "unknown kind"
    if not isinstance(cs.reverse, bool) or not isinstance(cs.n_certified, int) \
            or isinstance(cs.n_certified, bool) or cs.n_certified < 1:
        return "malformed flags"
    ell = cs.length_scale
    if not (isinstance(ell, float) and math.isfinite(ell) and ell > 0):
        return "length scale is not a positive number"
    g = cs.generators
    if not (_finite(g) and g.ndim == 2 and g.shape[1] == 3 and len(g) >= 1):
        return "generators are not a finite (k, 3) array"
    if not np.allclose(np.linalg.norm(g * [1.0, 1.0, ell], axis=1), 1.0, atol=1e-9):
        return "generators are not on the velocity sphere"
    if not (_finite(cs.center, (3,)) and _finite(cs.basis, (3, 3))):
        return "centre or basis is not finite"
    if abs(cs.center[2]) > 1e-12 or not math.isclose(float(np.linalg.norm(cs.center)), 1.0,
                                                     abs_tol=1e-9):
        return "centre is not a unit translation"
    if not (np.allclose(cs.basis @ cs.basis.T, np.eye(3), atol=1e-9)
            and np.allclose(cs.basis[0], cs.center, atol=1e-12)):
        return "basis is not orthonormal around the centre"
    radii = cs.min_turning_radius
    numbers = (cs.coverage, cs.certified_margin, cs.speed_linear, cs.speed_angular)
    if (not isinstance(radii, tuple) or len(radii) != 2
            or not all(isinstance(r, float) and r >= 0 for r in radii)
            or not all(isinstance(x, float) and math.isfinite(x) for x in numbers)
            or not 0.0 <= cs.coverage <= 1.0 or cs.speed_linear <= 0 or cs.speed_angular <= 0):
        return "numbers out of range"
    if cs.certified_margin < min_margin * (1 - 1e-12):
        return f"certified margin {cs.certified_margin:.3g} is below {min_margin:g}"
    p = cs.polygon
    if cs.kind == "line":
        want = 2 if cs.reverse else 1
        if not (_finite(p, (1, 2)) and not p.any() and len(g) == want
                and np.allclose(g[0], cs.center, atol=1e-12)
                and (want == 1 or np.allclose(g[1], -g[0], atol=1e-12))):
            return "malformed line control set"
    else:
        if not (_finite(p) and p.ndim == 2 and p.shape[1] == 2 and len(p) == len(g)
                and len(p) >= 3):
            return "polygon is not a finite (k, 2) array matching the generators"
        e = np.roll(p, -1, axis=0) - p
        turn = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
        if np.any(turn <= 0) or abs(float(np.sum(np.arctan2(
                turn, np.sum(e * np.roll(e, -1, axis=0), axis=1)))) - 2 * np.pi) > 1e-6:
            return "polygon is not convex and counter-clockwise"
        if np.any(e[:, 0] * (0 - p[:, 1]) - e[:, 1] * (0 - p[:, 0]) <= 0):
            return "polygon does not contain the centre"
        if not np.allclose(cs.chart_to_twist(p), g, atol=1e-9):
            return "generators are not the polygon's vertices"
    if margins is not None:
        t = np.vstack([g, cs.center[None], -g] if cs.reverse else [g, cs.center[None]])
        m = np.asarray(margins(t), dtype=float)
        if not np.all(m >= min_margin * (1 - 1e-9)):
            return "a generator is not P with the required margin for this assembly"
    return None


def cached_control_set(assembly: Assembly, speed_linear: float, speed_angular: float,
                       key: str | None = None, *, min_margin: float, version: str = "cs1",
                       build: Callable[[], ControlSet] | None = None) -> ControlSet:
    """The control set of ``assembly`` (``build()``, default
    :func:`stable_transport.control_set.build_control_set` with ``min_margin``), cached on disk
    by content ``key`` (default :func:`~stable_transport.control_set.assembly_key`) and margin,
    and checked on load by :func:`control_set_problem`, generators re-labelled. Returned at the
    given speeds; notes go to :func:`notes_to`."""
    key = f"{key or assembly_key(assembly)}-m{min_margin!r}"

    def check(cs):
        from .labels import margin

        try:
            margin(assembly, cs.generators[:1])
        except StableTransportError:  # no facets, so no margins: the structural checks only
            return control_set_problem(cs, min_margin)
        why = control_set_problem(cs, min_margin, lambda t: margin(assembly, t))
        if why is None:  # re-certify what it claims (issue 20, High-2)
            from .control_set import recertify_problem

            why = recertify_problem(cs, assembly, min_margin, lambda t: margin(assembly, t),
                                    coverage=build is None)
        return why

    cs, note = load_object(CONTROL_SET_KIND, key, version, ControlSet, check)
    _note(note)
    if cs is None:
        if build is None:
            from .control_set import build_control_set

            cs = build_control_set(assembly, speed_linear=speed_linear,
                                   speed_angular=speed_angular, min_margin=min_margin)
        else:
            cs = build()
        if control_set_problem(cs, min_margin) is None:
            _note(store_object(cs, kind=CONTROL_SET_KIND, key=key, version=version))
    return cs.with_speeds(speed_linear, speed_angular)


__all__ = ["Entry", "cache_dir", "cached_control_set", "cached_wrench_cone", "cone_problem",
           "control_set_problem", "decode_entry", "encode_entry", "load_object", "notes_to",
           "read_entry", "store_object", "write_entry"]
