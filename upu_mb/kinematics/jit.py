"""Where numba keeps its compiled kernels: a user cache directory, never the installed package.

numba's ``cache=True`` writes ``.nbi``/``.nbc`` files next to the source (``upu_mb/**/__pycache__``),
which fails or pollutes a read-only site-packages. Importing this module (before any ``@njit``
decorator runs, i.e. at the top of every module that defines kernels) points numba at
``<user cache dir>/upu_mb/numba`` (platformdirs; created on demand), unless the user already chose
one with ``NUMBA_CACHE_DIR``. The first call of each kernel in a fresh cache compiles it (about
1-3 s per kernel on the development machine; ``benchmarks/`` report that time separately); later
processes load it from the cache.

It also lets LLVM use 512-bit vectors on AVX-512 hosts. LLVM's ``skylake-avx512`` tuning prefers
256-bit ``ymm`` vectors (``prefer-256-bit``, against the clock drop of early AVX-512 parts); on the
development machine the vectorised 6-DOF kernel runs 1.6x faster with ``zmm`` (180 vs 290 ns per
pose). :func:`configure` appends ``-prefer-256-bit`` to numba's host CPU features when the host
has ``avx512f`` and the user did not choose ``NUMBA_CPU_FEATURES`` / ``NUMBA_CPU_NAME`` (set
``NUMBA_CPU_FEATURES`` to opt out). Results do not depend on the vector width (no fast-math: the
same IEEE operations in any lane). numba keys its cache by the feature string, so cached kernels
never mix widths. It applies to kernels compiled after the first import of this module, i.e. to the
whole process unless numba had already compiled something before.
"""

from __future__ import annotations

import os
from pathlib import Path

ENV = "NUMBA_CACHE_DIR"
#: the numba variables that, when set by the user, leave the CPU features alone
CPU_ENV = ("NUMBA_CPU_FEATURES", "NUMBA_CPU_NAME")


def default_cache_dir() -> Path:
    """The per-user directory for compiled kernels (``platformdirs.user_cache_dir('upu_mb')/numba``)."""
    import platformdirs

    return Path(platformdirs.user_cache_dir("upu_mb", appauthor=False)) / "numba"


def wide_vector_features(host_features: str) -> str | None:
    """``host_features`` with ``-prefer-256-bit`` appended if it has ``+avx512f``, else None.

    ``host_features`` is LLVM's comma-separated feature string (``+sse2,+avx512f,-avx512fp16,...``).
    """
    feats = host_features.split(",")
    if "+avx512f" not in feats or "-prefer-256-bit" in feats:
        return None
    return ",".join([*feats, "-prefer-256-bit"])


def configure_vector_width() -> str | None:
    """Allow 512-bit vectors in numba's code generation on an AVX-512 host (see the module docstring).

    Returns the feature string now in ``numba.core.config.CPU_FEATURES``, or None when left alone
    (no AVX-512, or the user set ``NUMBA_CPU_FEATURES`` / ``NUMBA_CPU_NAME``).
    """
    if any(os.environ.get(v) for v in CPU_ENV):
        return None
    from numba.core import config
    from numba.core.codegen import get_host_cpu_features

    if config.CPU_FEATURES is not None:  # type: ignore[attr-defined]  # pragma: no cover - numba's config file
        return None
    wide = wide_vector_features(get_host_cpu_features())
    if wide is not None:
        config.CPU_FEATURES = wide  # type: ignore[attr-defined]
    return wide


def configure() -> Path:
    """Point numba's cache at the user cache directory (or keep ``$NUMBA_CACHE_DIR``); return it.

    Safe to call more than once and after numba was imported (numba reads its configuration when a
    cached function is first compiled or loaded, and :func:`numba.core.config.reload_config` is
    called here when numba is already loaded).
    """
    chosen = os.environ.get(ENV)
    path = Path(chosen) if chosen else default_cache_dir()
    if not chosen:
        os.environ[ENV] = str(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:  # pragma: no cover - unwritable home: numba falls back to not caching (warns)
        pass
    import sys

    if "numba" in sys.modules:  # already imported elsewhere: make it re-read NUMBA_CACHE_DIR
        from numba.core import config

        config.CACHE_DIR = str(path)  # type: ignore[attr-defined]
    return path


CACHE_DIR: Path = configure()
#: the CPU feature string given to numba (None: numba's default host features)
CPU_FEATURES: str | None = configure_vector_width()

__all__ = ["CACHE_DIR", "CPU_ENV", "CPU_FEATURES", "ENV", "configure", "configure_vector_width",
           "default_cache_dir", "wide_vector_features"]
