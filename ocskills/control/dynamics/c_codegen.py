r"""CasADi functions compiled to C (``CodeGenerator`` + the system C compiler), cached on disk.

A CasADi SX function runs in CasADi's virtual machine; the same function generated as C and
compiled runs the same elementary operations in the same order, much faster for large
expressions such as the Jacobians of a multi-link model. :func:`compiled_c_function` returns
the compiled function loaded with ``casadi.external``, or ``None`` when that is not possible:
no C compiler (``$CC`` or ``cc`` on the ``PATH``), a failed compilation, or
``OCSKILLS_CASADI_C=0`` in the environment. Callers keep the virtual-machine function as the
fallback.

The shared libraries are cached under ``$OCSKILLS_CACHE`` (default ``~/.cache/ocskills``) in
``casadi/``, keyed by a hash of the serialized function, the CasADi version and the compiler
flags, so each function is compiled once per machine. The flags keep IEEE arithmetic
(``-O1 -ffp-contract=off``, no fast-math), so the compiled function returns the virtual
machine's results bit for bit (tested).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

#: Compiler flags: optimized, but no contraction to FMA and no fast-math (IEEE results).
FLAGS = ("-O1", "-ffp-contract=off", "-fPIC", "-shared")
#: Seconds a compilation may take before the virtual machine is kept.
COMPILE_TIMEOUT = 900.0


def cache_dir() -> Path:
    """Folder of the compiled functions (``$OCSKILLS_CACHE/casadi``)."""
    root = os.environ.get("OCSKILLS_CACHE") or os.path.join("~", ".cache", "ocskills")
    return Path(root).expanduser() / "casadi"


def c_compiler() -> str | None:
    """The C compiler to use (``$CC`` or ``cc``), or None if there is none or it is disabled."""
    if os.environ.get("OCSKILLS_CASADI_C", "1") == "0":
        return None
    return shutil.which(os.environ.get("CC", "cc"))


def compiled_c_function(fn: ca.Function) -> ca.Function | None:
    """``fn`` compiled to C and loaded (module docstring), or None to keep ``fn`` itself.

    Parameters
    ----------
    fn : casadi.Function
        An SX function without free variables.
    """
    compiler = c_compiler()
    if compiler is None:
        return None
    name = fn.name()
    digest = hashlib.sha1(fn.serialize().encode() + str(ca.CasadiMeta.version()).encode()
                          + " ".join(FLAGS).encode()).hexdigest()[:20]
    target = cache_dir() / f"{name}_{digest}.so"
    try:
        if not target.exists():
            _build(fn, compiler, target)
        return ca.external(name, str(target))
    except (OSError, RuntimeError, subprocess.SubprocessError):
        return None  # keep the virtual machine


def _build(fn: ca.Function, compiler: str, target: Path) -> None:
    """Generate and compile ``fn`` into ``target`` (written atomically: parallel runs race)."""
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
        source = f"{fn.name()}.c"
        gen = ca.CodeGenerator(source, {"with_header": False})
        gen.add(fn)
        gen.generate(tmp + os.sep)
        library = Path(tmp) / target.name
        subprocess.run([compiler, *FLAGS, source, "-o", str(library)], cwd=tmp, check=True,
                       capture_output=True, timeout=COMPILE_TIMEOUT)
        os.replace(library, target)
