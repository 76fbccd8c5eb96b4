"""The compiled model library and the signatures kept beside it: a process that loads the library calls its
functions from the signatures alone, which must be those of the CasADi functions it was compiled from."""
import casadi as ca
import numpy as np
import pytest

from pm5dof_plant import codegen, compiled, symbolic

pytestmark = pytest.mark.skipif(codegen._compiler() is None, reason="no C compiler")


def small_functions():
    x, y = ca.SX.sym("x", 3), ca.SX.sym("y", 2)
    return [ca.Function("pm5dof_test_outer", [x, y], [ca.mtimes(x, y.T), ca.sum1(x) * y]),
            ca.Function("pm5dof_test_norm", [x], [ca.norm_2(x)])]


def test_the_signatures_beside_the_model_library_are_its_functions():
    """The library the set-up compiled (scripts/setup.sh), its signatures as kept beside it."""
    compiled.functions()
    kept = codegen._read_signatures(compiled.library_path())
    assert kept == [codegen.Signature.of(function) for function in symbolic.build_functions()]


@pytest.mark.slow  # compiles (a C compiler's process)
def test_a_library_loaded_from_its_signatures_computes_what_casadi_does(tmp_path):
    target = tmp_path / "pm5dof_test.so"
    library, signatures = codegen.load_compiled(small_functions, target)
    assert [s.name for s in signatures] == ["pm5dof_test_outer", "pm5dof_test_norm"]
    assert signatures[0].output_shapes == ((3, 2), (2, 1))

    def no_functions():
        raise AssertionError("the CasADi functions were built although the signatures were kept")

    library, signatures = codegen.load_compiled(no_functions, target)  # from the cache: signatures alone
    outer = codegen.CompiledFunction(library, signatures[0])
    x, y = np.array([1.0, 2.0, 3.0]), np.array([4.0, -5.0])
    product, scaled = outer(x, y)
    assert np.array_equal(product, np.outer(x, y))
    assert np.array_equal(scaled, x.sum() * y)
    norm = codegen.CompiledFunction(library, signatures[1])
    assert norm(x)[0] == pytest.approx(np.linalg.norm(x), rel=1e-15)


@pytest.mark.slow
@pytest.mark.parametrize("damage", [None, b"", b"\x00\xff garbage", b'[{"name": "pm5dof_test_outer"}]'])
def test_missing_or_damaged_signatures_are_written_again_from_the_functions(tmp_path, damage):
    target = tmp_path / "pm5dof_test.so"
    _, first = codegen.load_compiled(small_functions, target)
    path = codegen.signatures_path(target)
    if damage is None:
        path.unlink()
    else:
        path.write_bytes(damage)
    _, again = codegen.load_compiled(small_functions, target)
    assert again == first
    assert codegen._read_signatures(target) == first


def test_a_sparse_function_is_refused_naming_it():
    x = ca.SX.sym("x", 2)
    sparse = ca.Function("pm5dof_test_sparse", [x], [ca.diag(x)])
    with pytest.raises(ValueError, match="pm5dof_test_sparse: output 0 is not dense"):
        codegen.Signature.of(sparse)
