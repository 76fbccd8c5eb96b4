"""The model's CasADi functions as compiled C, called through ctypes.

``build_functions()`` (symbolic.py) is turned into C by CasADi's code generator and compiled once into
a shared library kept in a cache folder (``$PM5DOF_CACHE_DIR``, else ``$XDG_CACHE_HOME/pm5dof``, else
``~/.cache/pm5dof``), named by a hash of the generator's source, the CasADi version and the compiler
flags, so an edit of the model rebuilds it and nothing else does. Several processes starting at once
share one build (a file lock). Calls go straight to the generated C entry points with preallocated
buffers: a few microseconds each.

Without a C compiler the same functions run in CasADi's own virtual machine (slower, same numbers);
``backend()`` says which one is in use and the reason.

``python -m pm5dof_plant.compiled`` builds the library ahead of time (the set-up script does).
"""
from __future__ import annotations

import ctypes
import fcntl
import hashlib
import logging
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from . import parameters, symbolic

_log = logging.getLogger("pm5dof_plant.compiled")
_CFLAGS = ("-O1", "-shared", "-fPIC")
_BACKEND_REASON = ""


def cache_dir() -> Path:
    env = os.environ.get("PM5DOF_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "pm5dof"


def _compiler() -> list[str] | None:
    cc = os.environ.get("CC")
    if cc:
        return shlex.split(cc)
    for name in ("cc", "gcc", "clang"):
        found = shutil.which(name)
        if found:
            return [found]
    return None


def generated_code_key(sources, *inputs: str) -> str:
    """The cache key of generated code: its generator's source files, its ``inputs`` (what else it is built
    from), the CasADi version and the compiler flags (the model library's and the network's caches)."""
    digest = hashlib.sha256()
    for text in inputs:
        digest.update(text.encode())
    for path in sources:
        digest.update(Path(path).read_bytes())
    digest.update(ca.__version__.encode())
    digest.update(" ".join(_CFLAGS).encode())
    return digest.hexdigest()


def source_hash(sources=None) -> str:
    """The cache key of the model library: the generator's source (the symbolic model, the parameters it reads
    and this module, which writes the C). ``sources``: the files to hash instead of the generator's own (a
    test's edited copy)."""
    return generated_code_key(sources or (symbolic.__file__, parameters.__file__, __file__))[:16]


def library_path() -> Path:
    return cache_dir() / f"pm5dof_model_{source_hash()}.so"


def build_library(force: bool = False) -> Path:
    """Generate and compile the model library if it is not in the cache; return its path."""
    return compile_functions(symbolic.build_functions, library_path(), force)


def compile_functions(make_functions, target: Path, force: bool = False) -> Path:
    """Generate C for ``make_functions()`` (CasADi functions) and compile it into ``target`` (cached)."""
    if target.exists() and not force:
        return target
    compiler = _compiler()
    if compiler is None:
        raise RuntimeError("no C compiler found (cc, gcc, clang or $CC)")
    target.parent.mkdir(parents=True, exist_ok=True)
    with open(target.with_suffix(".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if target.exists() and not force:
            return target
        with tempfile.TemporaryDirectory(dir=target.parent) as work:
            source = Path(work) / "pm5dof_model.c"
            generator = ca.CodeGenerator(source.name, {"with_header": False})
            for function in make_functions():
                generator.add(function)
            generator.generate(work + os.sep)
            output = Path(work) / target.name
            command = [*compiler, *_CFLAGS, str(source), "-o", str(output), "-lm"]
            _log.info("compiling %s: %s", target.name, " ".join(command))
            result = subprocess.run(command, capture_output=True, text=True)
            if result.returncode != 0:
                raise RuntimeError(f"compiling {target.name} failed: {' '.join(command)}\n{result.stderr[-2000:]}")
            os.replace(output, target)
    return target


class CompiledFunction:
    """One generated C function with preallocated input, output and work buffers.

    ``__call__`` copies the inputs in, runs the C code and returns new arrays shaped like the
    CasADi outputs (matrices are column-major in CasADi, returned as normal numpy matrices).
    """

    def __init__(self, library: ctypes.CDLL, function: ca.Function):
        self.name = function.name()
        entry = getattr(library, self.name)
        entry.argtypes = [ctypes.c_void_p] * 4 + [ctypes.c_int]
        entry.restype = ctypes.c_int
        sizes = [ctypes.c_longlong() for _ in range(4)]
        getattr(library, self.name + "_work")(*[ctypes.byref(s) for s in sizes])
        self.inputs = [np.zeros(function.nnz_in(i)) for i in range(function.n_in())]
        self.outputs = [np.zeros(function.nnz_out(i)) for i in range(function.n_out())]
        self._shapes = [function.size_out(i) for i in range(function.n_out())]
        for i in range(function.n_in()):
            if not function.sparsity_in(i).is_dense():
                raise ValueError(f"{self.name}: input {i} is not dense")
        for i in range(function.n_out()):
            if not function.sparsity_out(i).is_dense():
                raise ValueError(f"{self.name}: output {i} is not dense")
        self._arg = (ctypes.c_void_p * max(sizes[0].value, len(self.inputs)))(*[a.ctypes.data for a in self.inputs])
        self._res = (ctypes.c_void_p * max(sizes[1].value, len(self.outputs)))(*[a.ctypes.data for a in self.outputs])
        self._iw = (ctypes.c_longlong * max(sizes[2].value, 1))()
        self._w = (ctypes.c_double * max(sizes[3].value, 1))()
        self._entry = entry
        self._args = (self._arg, self._res, self._iw, self._w, 0)

    def run(self) -> None:
        """Evaluate on what is in ``self.inputs``; the results are left in ``self.outputs``."""
        if self._entry(*self._args) != 0:
            raise RuntimeError(f"{self.name}: the generated code reported an error")

    def __call__(self, *args):
        for buffer, value in zip(self.inputs, args, strict=True):
            buffer[:] = np.ravel(value, order="F")
        self.run()
        return [out.reshape(shape, order="F").copy() if shape[1] > 1 else out.copy()
                for out, shape in zip(self.outputs, self._shapes, strict=True)]


class VirtualMachineFunction:
    """The same interface as CompiledFunction, evaluated by CasADi itself (no compiler needed)."""

    def __init__(self, function: ca.Function):
        self.name = function.name()
        self._function = function
        self._shapes = [function.size_out(i) for i in range(function.n_out())]

    def __call__(self, *args):
        results = self._function(*[np.asarray(a, dtype=float) for a in args])
        if not isinstance(results, (list, tuple)):
            results = [results]
        return [np.array(r, dtype=float) if shape[1] > 1 else np.array(r, dtype=float).ravel()
                for r, shape in zip(results, self._shapes, strict=True)]


_SHARED: dict | None = None  # the immutable part, built once per process: the CasADi functions and the library


def _shared() -> dict:
    """The CasADi functions and the loaded library (or None and the reason): what every workspace shares."""
    global _SHARED, _BACKEND_REASON
    if _SHARED is not None:
        return _SHARED
    symbolic_functions = symbolic.build_functions()
    library = None
    if os.environ.get("PM5DOF_BACKEND", "compiled") == "casadi":
        _BACKEND_REASON = "PM5DOF_BACKEND=casadi"
    else:
        try:
            library = ctypes.CDLL(str(build_library()))
            _BACKEND_REASON = f"compiled C ({library_path()})"
        except (RuntimeError, OSError) as exc:
            _BACKEND_REASON = f"CasADi virtual machine: {exc}"
            _log.warning("falling back to CasADi's virtual machine (slower): %s", exc)
    _SHARED = {"functions": symbolic_functions, "library": library}
    return _SHARED


def functions() -> dict:
    """A workspace: name (without the ``pm5dof_`` prefix) -> callable, compiled where possible.

    As pinocchio separates a model from its data: the generated code and the library are loaded once per
    process, and each call returns callables with buffers of their own (inputs, outputs, work arrays), so two
    Mechanism or Plant instances, or two threads with one each, never write into each other's buffers."""
    shared = _shared()
    library = shared["library"]
    table = {}
    for function in shared["functions"]:
        short = function.name().removeprefix("pm5dof_")
        table[short] = CompiledFunction(library, function) if library is not None else VirtualMachineFunction(function)
    return table


def backend() -> str:
    """Which evaluation backend the model uses, and why."""
    _shared()
    return _BACKEND_REASON


def main(argv=None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    force = "--force" in (argv if argv is not None else sys.argv[1:])
    path = build_library(force=force)
    print(f"pm5dof model library: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
