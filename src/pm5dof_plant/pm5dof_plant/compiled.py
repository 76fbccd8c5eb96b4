"""The model's CasADi functions as compiled C, called through ctypes.

``build_functions()`` (symbolic.py) is turned into C and compiled once into a cached shared library
(``codegen``: named by a hash of the generator's source, the CasADi version and the compiler flags, so an edit
of the model rebuilds it and nothing else does). Calls go straight to the generated C entry points with
preallocated buffers: a few microseconds each.

Without a C compiler the same functions run in CasADi's own virtual machine (slower, same numbers);
``backend()`` says which one is in use and the reason.

``python -m pm5dof_plant.compiled`` builds the library ahead of time (the set-up script does).
"""
from __future__ import annotations

import logging
import os
import sys
from pathlib import Path

from . import codegen, parameters, symbolic
from .codegen import CompiledFunction, VirtualMachineFunction, generated_code_key, load_compiled

_log = logging.getLogger("pm5dof_plant.compiled")
_BACKEND_REASON = ""


def source_hash(sources=None) -> str:
    """The cache key of the model library: the generator's source (the symbolic model, the parameters it reads,
    this module and the code generator, which writes the C). ``sources``: the files to hash instead of the
    generator's own (a test's edited copy)."""
    return generated_code_key(sources or (symbolic.__file__, parameters.__file__, __file__, codegen.__file__))[:16]


def library_path() -> Path:
    return codegen.cache_dir() / f"pm5dof_model_{source_hash()}.so"


def build_library(force: bool = False) -> Path:
    """Generate and compile the model library if it is not in the cache; return its path."""
    return codegen.compile_functions(symbolic.build_functions, library_path(), force)


_SHARED: dict | None = None  # the immutable part, loaded once per process: the library and its functions' signatures


def _shared() -> dict:
    """The loaded library and its functions' signatures (compiled C), or the CasADi functions (the virtual
    machine) and the reason: what every workspace shares. The CasADi functions are built only where they are
    needed (no library yet, or no compiler), not in every process that loads the library."""
    global _SHARED, _BACKEND_REASON
    if _SHARED is not None:
        return _SHARED
    if os.environ.get("PM5DOF_BACKEND", "compiled") == "casadi":
        _BACKEND_REASON = "PM5DOF_BACKEND=casadi"
    else:
        try:
            library, signatures = load_compiled(symbolic.build_functions, library_path())
            _BACKEND_REASON = f"compiled C ({library_path()})"
            _SHARED = {"library": library, "signatures": signatures}
            return _SHARED
        except (RuntimeError, OSError) as exc:
            _BACKEND_REASON = f"CasADi virtual machine: {exc}"
            _log.warning("falling back to CasADi's virtual machine (slower): %s", exc)
    _SHARED = {"functions": symbolic.build_functions()}
    return _SHARED


def functions() -> dict:
    """A workspace: name (without the ``pm5dof_`` prefix) -> callable, compiled where possible.

    As pinocchio separates a model from its data: the generated code and the library are loaded once per
    process, and each call returns callables with buffers of their own (inputs, outputs, work arrays), so two
    Mechanism or Plant instances, or two threads with one each, never write into each other's buffers."""
    shared = _shared()
    if "library" in shared:
        return {signature.name.removeprefix("pm5dof_"): CompiledFunction(shared["library"], signature)
                for signature in shared["signatures"]}
    return {function.name().removeprefix("pm5dof_"): VirtualMachineFunction(function)
            for function in shared["functions"]}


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
