"""The report's section cache: a user cache directory, a format that cannot execute, verified entries.

* **Where.** ``$UPU_MB_CACHE_DIR`` if set, else ``platformdirs.user_cache_dir("upu_mb")``; entries go to
  its ``report/`` sub-directory, created on demand. Nothing is ever read from the report's output folder.
* **Format.** One file per entry, ``<section>-<key>.upc``: the magic line :data:`MAGIC`, an 8-byte
  big-endian header length, a UTF-8 JSON header (the section's text fields, statements, problems, the
  list of exported files with their sizes and SHA-256) and the exported files' bytes concatenated. JSON
  and raw bytes only: loading an entry cannot run code (no pickle anywhere in the package).
* **Verification.** The header carries a SHA-256 of (format, key, header body, every blob); on load
  the digest, the key the entry claims, each file's size and SHA-256 and every field's type are checked.
  Anything that does not verify (truncated, edited, planted, renamed to another key, an older format)
  is ignored and the section recomputed.
* **Key.** :func:`cache_key` hashes the inputs (geometry and Tables geometry in their TOML form, the
  section id and ``VERSION``, the package version, the quick flag, the Python version) and the source of
  every ``upu_mb`` module in the section's real import closure (:func:`import_closure`: parsed with
  :mod:`ast`, imports inside functions and ``require("...")``/``import_module("...")`` names included,
  followed transitively, parent packages included). No hand-written dependency list is involved.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import json
import os
import sys
from collections.abc import Mapping
from dataclasses import fields
from functools import lru_cache
from pathlib import Path
from typing import Any

from upu_mb.fileio import write_bytes
from upu_mb.paper.statements import Statement
from upu_mb.report.sections._base import Problem, SectionResult

#: environment variable that overrides the cache directory
ENV_VAR = "UPU_MB_CACHE_DIR"
#: first bytes of every entry; bump the number to invalidate every entry of an older format
MAGIC = b"UPU-MB-REPORT-CACHE 2\n"
SUFFIX = ".upc"
#: entries kept per section (the most recently written), so alternating geometries stay cached
KEEP_PER_SECTION = 12
#: refuse to read an entry larger than this [bytes] (a report section is a few MB at most)
MAX_ENTRY_BYTES = 256 * 1024 * 1024
_ROOT = "upu_mb"


# ----------------------------------------------------------------------------- location
def cache_root() -> Path:
    """Directory holding the report cache entries (not created here)."""
    env = os.environ.get(ENV_VAR)
    if env:
        return Path(env).expanduser() / "report"
    import platformdirs

    return Path(platformdirs.user_cache_dir(_ROOT)) / "report"


# ----------------------------------------------------------------------------- import closure
def _module_file(modname: str) -> Path | None:
    try:
        spec = importlib.util.find_spec(modname)
    except (ImportError, ValueError):
        return None
    if spec is None or spec.origin is None or not os.path.isfile(spec.origin):
        return None
    return Path(spec.origin)


def _is_package(path: Path) -> bool:
    return path.name == "__init__.py"


def _resolve_relative(current: str, is_pkg: bool, level: int, module: str | None) -> str:
    parts = current.split(".")
    base = parts if is_pkg else parts[:-1]
    if level > 1:
        base = base[: len(base) - (level - 1)]
    return ".".join([*base, module] if module else base)


def _static_imports(modname: str, path: Path) -> set[str]:
    """Names of ``upu_mb`` modules that ``path`` imports anywhere (top level, functions, ``require``)."""
    try:
        tree = ast.parse(path.read_bytes(), filename=str(path))
    except (SyntaxError, ValueError, OSError):
        return set()
    pkg = _is_package(path)
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = _resolve_relative(modname, pkg, node.level, node.module)
            found.add(base)
            found.update(f"{base}.{a.name}" for a in node.names if a.name != "*")  # submodules, if they are
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant) \
                and isinstance(node.args[0].value, str):
            fn = node.func
            fname = fn.id if isinstance(fn, ast.Name) else fn.attr if isinstance(fn, ast.Attribute) else ""
            if fname == "require":  # upu_mb.report.sections._base.require("kinematics.model")
                found.add(f"{_ROOT}.{node.args[0].value}")
            elif fname == "import_module":
                found.add(node.args[0].value)
    return {m for m in found if m == _ROOT or m.startswith(_ROOT + ".")}


@lru_cache(maxsize=256)
def _closure_cached(modname: str, stamp: tuple[tuple[str, float], ...]) -> tuple[frozenset[str], frozenset[str]]:
    del stamp  # part of the lru key only
    seen: set[str] = set()
    missing: set[str] = set()
    todo = [modname]
    while todo:
        m = todo.pop()
        if m in seen or m in missing:
            continue
        path = _module_file(m)
        if path is None:  # not installed, or an attribute named in a from-import (stable either way)
            missing.add(m)
            continue
        seen.add(m)
        parts = m.split(".")  # importing a.b.c runs a/__init__ and a/b/__init__ too
        todo.extend(".".join(parts[:k]) for k in range(1, len(parts)))
        todo.extend(_static_imports(m, path) - seen)
    return frozenset(seen), frozenset(missing)


def import_closure(modname: str) -> frozenset[str]:
    """Every ``upu_mb`` module that importing and running ``modname`` can execute (static analysis).

    Followed transitively: ``import x``, ``from x import y`` (``y`` when it is a module), relative
    imports, imports inside functions, ``require("a.b")`` (= ``upu_mb.a.b``) and
    ``importlib.import_module("upu_mb.…")`` with a literal name; parent packages are included.
    """
    return _closure_cached(modname, _stamp())[0]


def missing_imports(modname: str) -> frozenset[str]:
    """Names the closure of ``modname`` imports that are not installed modules (part of the key, so a
    module that appears or disappears changes it)."""
    return _closure_cached(modname, _stamp())[1]


def _stamp() -> tuple[tuple[str, float], ...]:
    """mtimes of the package's files (invalidates the memoised closures when a source changes)."""
    root = _module_file(_ROOT)
    if root is None:  # pragma: no cover
        return ()
    out = []
    for p in sorted(root.parent.rglob("*.py")):
        try:
            out.append((str(p), p.stat().st_mtime))
        except OSError:
            continue
    return tuple(out)


def cache_key(inputs: Mapping[str, Any], section_module: str) -> str:
    """SHA-256 (hex, 32 chars) of the inputs and the source of the section's import closure.

    Args:
        inputs: JSON-serialisable description of the run's inputs (geometry TOML dicts, flags, …).
        section_module: dotted name of the section module.
    """
    import upu_mb

    h = hashlib.sha256()
    payload = {"inputs": dict(inputs), "package": upu_mb.__version__, "python": list(sys.version_info[:2]),
               "format": MAGIC.decode().strip()}
    h.update(json.dumps(payload, sort_keys=True, default=str).encode())
    for dep in sorted(import_closure(section_module)):
        path = _module_file(dep)
        h.update(dep.encode() + b"\0")
        h.update(hashlib.sha256(path.read_bytes() if path is not None else b"<missing>").digest())
    for name in sorted(missing_imports(section_module)):
        h.update(b"missing\0" + name.encode() + b"\0")
    return h.hexdigest()[:32]


# ----------------------------------------------------------------------------- (de)serialisation
def _digest(key: str, body: bytes, blobs: list[bytes]) -> str:
    h = hashlib.sha256(MAGIC)
    h.update(key.encode() + b"\0")
    h.update(hashlib.sha256(body).digest())
    for b in blobs:
        h.update(hashlib.sha256(b).digest())
    return h.hexdigest()


def encode(key: str, res: SectionResult) -> bytes:
    """Serialise a section result (JSON header + raw file bytes); ``cached``/``elapsed`` are not stored."""
    blobs = [data for _, data in res.files]
    body = {
        "id": res.id, "title": res.title, "status": res.status, "body_html": res.body_html, "note": res.note,
        "methods": list(res.methods),
        "statements": [{f.name: getattr(s, f.name) for f in fields(Statement)} for s in res.statements],
        "problems": [{"severity": p.severity, "message": p.message, "section": p.section} for p in res.problems],
        "files": [[rel, len(data), hashlib.sha256(data).hexdigest()] for rel, data in res.files],
    }
    body_bytes = json.dumps(body, sort_keys=True, ensure_ascii=False).encode("utf-8")
    header = json.dumps({"key": key, "sha256": _digest(key, body_bytes, blobs), "body": body},
                        sort_keys=True, ensure_ascii=False).encode("utf-8")
    return MAGIC + len(header).to_bytes(8, "big") + header + b"".join(blobs)


class _Invalid(Exception):
    pass


def _str(v: Any) -> str:
    if not isinstance(v, str):
        raise _Invalid
    return v


def decode(key: str, raw: bytes) -> SectionResult:
    """Inverse of :func:`encode`; raises ``ValueError`` if the entry does not verify (any field, any byte)."""
    try:
        if not raw.startswith(MAGIC) or len(raw) < len(MAGIC) + 8:
            raise _Invalid
        n = int.from_bytes(raw[len(MAGIC): len(MAGIC) + 8], "big")
        start = len(MAGIC) + 8
        header = json.loads(raw[start: start + n].decode("utf-8"))
        if not isinstance(header, dict) or header.get("key") != key or not isinstance(header.get("body"), dict):
            raise _Invalid
        body = header["body"]
        body_bytes = json.dumps(body, sort_keys=True, ensure_ascii=False).encode("utf-8")
        listing = body.get("files")
        if not isinstance(listing, list):
            raise _Invalid
        blobs: list[bytes] = []
        pos = start + n
        for item in listing:
            if not (isinstance(item, list) and len(item) == 3 and isinstance(item[1], int) and item[1] >= 0):
                raise _Invalid
            blob = raw[pos: pos + item[1]]
            if len(blob) != item[1] or hashlib.sha256(blob).hexdigest() != item[2]:
                raise _Invalid
            blobs.append(blob)
            pos += item[1]
        if pos != len(raw) or header.get("sha256") != _digest(key, body_bytes, blobs):
            raise _Invalid
        status = _str(body["status"])
        if status not in ("ok", "unavailable", "error"):
            raise _Invalid
        statements = []
        for s in body["statements"]:
            if not isinstance(s, dict) or set(s) != {f.name for f in fields(Statement)}:
                raise _Invalid
            statements.append(Statement(**{k: _str(v) for k, v in s.items()}))  # type: ignore[arg-type]
        problems = []
        for p in body["problems"]:
            if not isinstance(p, dict) or _str(p.get("severity")) not in ("error", "warning", "info"):
                raise _Invalid
            problems.append(Problem(p["severity"], _str(p.get("message")), _str(p.get("section"))))
        files = tuple((_safe_rel(_str(item[0])), blob) for item, blob in zip(listing, blobs, strict=True))
        return SectionResult(_str(body["id"]), _str(body["title"]), status,  # type: ignore[arg-type]
                             _str(body["body_html"]), files, tuple(statements), tuple(problems),
                             _str(body["note"]), methods=tuple(_str(m) for m in body["methods"]))
    except (_Invalid, KeyError, TypeError, ValueError, UnicodeDecodeError, RecursionError) as exc:
        raise ValueError(f"cache entry does not verify ({type(exc).__name__})") from None


def _safe_rel(rel: str) -> str:
    """A relative path inside the report folder (no absolute path, no '..', no NUL)."""
    p = Path(rel)
    if not rel or "\0" in rel or p.is_absolute() or ".." in p.parts or "\\" in rel:
        raise _Invalid
    return rel


# ----------------------------------------------------------------------------- store / load
def entry_path(root: Path, sid: str, key: str) -> Path:
    """File of the entry of section ``sid`` under ``key``."""
    return root / f"{sid}-{key}{SUFFIX}"


def load(root: Path, sid: str, key: str) -> SectionResult | None:
    """The verified entry, or None (missing, unreadable, or not verifying: it is then recomputed)."""
    path = entry_path(root, sid, key)
    try:
        if not path.is_file() or path.stat().st_size > MAX_ENTRY_BYTES:
            return None
        raw = path.read_bytes()
    except OSError:
        return None
    try:
        res = decode(key, raw)
    except ValueError:
        return None
    return res if res.id == sid else None


def store(root: Path, sid: str, key: str, res: SectionResult) -> None:
    """Atomic write of one entry (temp file in the same folder + rename); old entries beyond
    :data:`KEEP_PER_SECTION` are removed. A cache that cannot be written only costs time."""
    try:
        root.mkdir(parents=True, exist_ok=True)
        final = entry_path(root, sid, key)
        write_bytes(final, encode(key, res))
        olds = sorted(root.glob(f"{sid}-*{SUFFIX}"), key=lambda p: p.stat().st_mtime, reverse=True)
        for old in olds[KEEP_PER_SECTION:]:
            old.unlink(missing_ok=True)
    except OSError:
        pass
