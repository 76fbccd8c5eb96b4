"""Code generation for the workbench: CasADi functions turned into C, compiled once into a cached shared library,
and called through ctypes with preallocated buffers (a few microseconds a call).

The cache folder is ``$PM5DOF_CACHE_DIR``, else ``$XDG_CACHE_HOME/pm5dof``, else ``~/.cache/pm5dof``; a library is
named by ``generated_code_key``: its generator's source files, what else it is built from, the CasADi version and
the compiler flags, so an edit of a generator rebuilds it and nothing else does. Several processes starting at
once share one build (a file lock). Used by the model (``compiled``) and the FK network (``pm5dof_fk.network``).
"""
from __future__ import annotations

import ctypes
import fcntl
import hashlib
import json
import logging
import os
import shlex
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

_log = logging.getLogger("pm5dof_plant.codegen")
_CFLAGS = ("-O1", "-shared", "-fPIC")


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


@dataclass(frozen=True)
class Signature:
    """What calling a generated C function needs to know of its CasADi function: its name, the number of values
    of each input and output, and each output's shape. Kept beside the compiled library (``NAME.json``), so a
    process that loads the library need not build the CasADi functions again (0.1 s of CPU for the model, in
    every node's start)."""

    name: str
    inputs: tuple[int, ...]
    outputs: tuple[int, ...]
    output_shapes: tuple[tuple[int, int], ...]

    @classmethod
    def of(cls, function: ca.Function) -> "Signature":
        for kind, count, sparsity in (("input", function.n_in(), function.sparsity_in),
                                      ("output", function.n_out(), function.sparsity_out)):
            for i in range(count):
                if not sparsity(i).is_dense():
                    raise ValueError(f"{function.name()}: {kind} {i} is not dense")
        return cls(function.name(), tuple(function.nnz_in(i) for i in range(function.n_in())),
                   tuple(function.nnz_out(i) for i in range(function.n_out())),
                   tuple(tuple(function.size_out(i)) for i in range(function.n_out())))

    def to_json(self) -> dict:
        return {"name": self.name, "inputs": list(self.inputs), "outputs": list(self.outputs),
                "output_shapes": [list(shape) for shape in self.output_shapes]}

    @classmethod
    def from_json(cls, entry: dict) -> "Signature":
        return cls(str(entry["name"]), tuple(int(n) for n in entry["inputs"]),
                   tuple(int(n) for n in entry["outputs"]),
                   tuple((int(rows), int(cols)) for rows, cols in entry["output_shapes"]))


def signatures_path(target: Path) -> Path:
    return target.with_suffix(".json")


def _write_signatures(functions, target: Path) -> list[Signature]:
    signatures = [Signature.of(function) for function in functions]
    path = signatures_path(target)
    scratch = path.with_name(f".{path.name}.{os.getpid()}")
    scratch.write_text(json.dumps([signature.to_json() for signature in signatures], indent=1))
    os.replace(scratch, path)
    return signatures


def _read_signatures(target: Path) -> list[Signature] | None:
    """The signatures kept beside ``target``, or None when there are none or they cannot be read (then they are
    written again from the functions)."""
    try:
        entries = json.loads(signatures_path(target).read_text())
        return [Signature.from_json(entry) for entry in entries]
    except (OSError, ValueError, TypeError, KeyError):
        return None


def compile_functions(make_functions, target: Path, force: bool = False) -> Path:
    """Generate C for ``make_functions()`` (CasADi functions) and compile it into ``target`` (cached), with the
    functions' signatures beside it."""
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
        functions = list(make_functions())
        with tempfile.TemporaryDirectory(dir=target.parent) as work:
            source = Path(work) / "pm5dof_model.c"
            generator = ca.CodeGenerator(source.name, {"with_header": False})
            for function in functions:
                generator.add(function)
            generator.generate(work + os.sep)
            output = Path(work) / target.name
            command = [*compiler, *_CFLAGS, str(source), "-o", str(output), "-lm"]
            _log.info("compiling %s: %s", target.name, " ".join(command))
            result = subprocess.run(command, capture_output=True, text=True)
            if result.returncode != 0:
                raise RuntimeError(f"compiling {target.name} failed: {' '.join(command)}\n{result.stderr[-2000:]}")
            _write_signatures(functions, target)
            os.replace(output, target)
    return target


def load_compiled(make_functions, target: Path, force: bool = False) -> tuple[ctypes.CDLL, list[Signature]]:
    """The compiled library of ``make_functions()`` at ``target`` (compiled first if it is not in the cache) and
    its functions' signatures, in order. The CasADi functions are built only to compile them or when their
    signatures beside the library are missing or unreadable (then written again)."""
    path = compile_functions(make_functions, target, force)
    signatures = _read_signatures(path)
    if signatures is None:
        signatures = _write_signatures(make_functions(), path)
    return ctypes.CDLL(str(path)), signatures


class CompiledFunction:
    """One generated C function with preallocated input, output and work buffers.

    ``__call__`` copies the inputs in, runs the C code and returns new arrays shaped like the
    CasADi outputs (matrices are column-major in CasADi, returned as normal numpy matrices).
    """

    def __init__(self, library: ctypes.CDLL, signature: Signature):
        self.name = signature.name
        entry = getattr(library, self.name)
        entry.argtypes = [ctypes.c_void_p] * 4 + [ctypes.c_int]
        entry.restype = ctypes.c_int
        sizes = [ctypes.c_longlong() for _ in range(4)]
        getattr(library, self.name + "_work")(*[ctypes.byref(s) for s in sizes])
        self.inputs = [np.zeros(n) for n in signature.inputs]
        self.outputs = [np.zeros(n) for n in signature.outputs]
        self._shapes = list(signature.output_shapes)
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
