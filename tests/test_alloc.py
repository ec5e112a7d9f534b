"""Work arrays on the stack of a kernel without reference counting, on the heap elsewhere (rockslide._alloc)."""

import ast
from pathlib import Path

import numpy as np
import pytest
from numba import njit
from numba.core.errors import NumbaError

import rockslide
from rockslide._alloc import B1, F8, I8, empty, full, ones, zeros
from rockslide.integrate import kernel as kn
from rockslide.integrate.solvers import Dop853


@njit(inline="always")
def _made(n):
    """Arrays of every kind the constructors make: 1, 2 and 3 dimensions, three element types."""
    return empty(n, F8), empty((n, 3), F8), empty((2, n, 4), F8), zeros(n, B1), ones((n, 2), B1), full(n, -1, I8), full((2, 2), np.nan, F8)


@njit(_nrt=False)
def _on_stack(n, out, layout):
    """Fills the stack arrays with distinct values and reads them back: ``out`` their sums, ``layout`` their strides."""
    a, b, c, z, o, m, f = _made(n)
    for i in range(n):
        a[i] = 1.0 + i
        for j in range(3):
            b[i, j] = 100.0 + 10.0 * i + j
    for p in range(2):
        for i in range(n):
            for j in range(4):
                c[p, i, j] = 1000.0 + 100.0 * p + 10.0 * i + j
    # each array is written whole before any is read: overlapping memory would change a sum
    sa = sb = sc = 0.0
    for i in range(n):
        sa += a[i]
        for j in range(3):
            sb += b[i, j]
    for p in range(2):
        for i in range(n):
            for j in range(4):
                sc += c[p, i, j]
    nz = no = 0
    sm = 0
    for i in range(n):
        nz += z[i]
        sm += m[i]
        for j in range(2):
            no += o[i, j]
    nf = 0
    for i in range(2):
        for j in range(2):
            nf += np.isnan(f[i, j])
    out[0], out[1], out[2], out[3], out[4], out[5], out[6] = sa, sb, sc, nz, no, sm, nf
    layout[0], layout[1], layout[2], layout[3], layout[4] = b.strides[0], b.strides[1], c.strides[0], c.strides[1], c.strides[2]


@njit
def _on_heap(n):
    return _made(n)


def test_stack_arrays_in_a_kernel_without_reference_counting():
    n = 5
    out, layout = np.zeros(7), np.zeros(5, dtype=np.int64)
    _on_stack(n, out, layout)
    expected = [
        sum(1.0 + i for i in range(n)),
        sum(100.0 + 10.0 * i + j for i in range(n) for j in range(3)),
        sum(1000.0 + 100.0 * p + 10.0 * i + j for p in range(2) for i in range(n) for j in range(4)),
        0,  # zeros
        2 * n,  # ones
        -n,  # full(-1)
        4,  # full(nan)
    ]
    assert out.tolist() == expected
    # C order: bytes of one element, then of one row
    assert layout.tolist() == [3 * 8, 8, n * 4 * 8, 4 * 8, 8]


def _calls(node):
    """The names called in ``node``: ``f(...)`` and ``mod.f(...)`` both give ``f``, with whether
    it is a bare name."""
    for n in ast.walk(node):
        if isinstance(n, ast.Call):
            if isinstance(n.func, ast.Name):
                yield n.func.id, True
            elif isinstance(n.func, ast.Attribute):
                yield n.func.attr, False


def _alloc_sources():
    """Per module of the package: its tree and the names it imports from rockslide._alloc."""
    out = {}
    for path in sorted(Path(rockslide.__file__).parent.rglob("*.py")):
        tree = ast.parse(path.read_text())
        names = {
            a.asname or a.name
            for n in ast.walk(tree)
            if isinstance(n, ast.ImportFrom) and (n.module or "").endswith("_alloc")
            for a in n.names
        }
        if path.name == "_alloc.py":
            names |= {"empty", "full"}
        out[path] = (tree, names)
    return out


def _njit_keywords(f):
    """The keywords of ``f``'s ``@njit(...)`` decorator, None if it is not a kernel."""
    for d in f.decorator_list:
        if isinstance(d, ast.Call) and getattr(d.func, "id", "") == "njit":
            return {k.arg: k.value for k in d.keywords}
        if getattr(d, "id", "") == "njit":
            return {}
    return None


def _returns_made(f, makes):
    """Whether ``f`` returns what it made: a return holding a call of ``makes``, or a name bound to one."""
    made = {
        t.id
        for n in ast.walk(f)
        if isinstance(n, ast.Assign) and any(makes(name, bare) for name, bare in _calls(n.value))
        for t in n.targets
        if isinstance(t, ast.Name)
    }
    return any(
        isinstance(n, ast.Return)
        and n.value is not None
        and (any(makes(name, bare) for name, bare in _calls(n.value)) or (isinstance(n.value, ast.Name) and n.value.id in made))
        for n in ast.walk(f)
    )


#: rockslide._alloc's own makers (``np.zeros`` and the like are not theirs)
_ALLOC = {"empty", "zeros", "ones", "full"}


def _makes(name, bare, imported, constructors):
    """Whether a call of ``name`` makes work arrays: one of _alloc's, by the name its module imports, or a
    constructor of the package's (``mod.new_work()`` too)."""
    return (bare and name in imported) or (name in constructors and (bare or name not in _ALLOC))


def test_the_packages_constructors_keep_the_stack_rules():
    """The rules of rockslide._alloc, read from the sources: a kernel that returns work arrays it
    made (with empty, zeros, ones or full, or another such kernel) is inlined where it is called and
    has no ``_nrt=False`` of its own, and no kernel makes work arrays inside a loop."""
    funcs = [(f, names) for tree, names in _alloc_sources().values() for f in ast.walk(tree) if isinstance(f, ast.FunctionDef)]
    kernels = [(f, names, kw) for f, names in funcs if (kw := _njit_keywords(f)) is not None]
    constructors: set[str] = set()
    while True:
        more = {
            f.name
            for f, names, _ in kernels
            if f.name not in constructors
            and _returns_made(f, lambda name, bare, names=names, known=constructors: _makes(name, bare, names, known))
        }
        if not more:
            break
        constructors |= more
    # (read from the package as it is: the compiled loop's work arrays, and _alloc's own)
    assert {"new_work", "new_impact_work", "new_choose_work", "new_scratch", "new_bracket", "new_switch_work", "full"} <= constructors
    assert "run_hybrid" not in constructors
    for f, _, kw in kernels:
        if f.name in constructors:
            assert isinstance(kw.get("inline"), ast.Constant) and kw["inline"].value == "always", f.name
            assert "_nrt" not in kw, f.name
    in_loops = [
        (f.name, name)
        for f, names, _ in kernels
        for loop in ast.walk(f)
        if isinstance(loop, (ast.For, ast.While))
        for stmt in loop.body + loop.orelse
        for name, bare in _calls(stmt)
        if _makes(name, bare, names, constructors)
    ]
    assert in_loops == []


def test_heap_arrays_in_a_kernel_with_reference_counting():
    """The same constructor called with reference counting returns arrays Python owns."""
    a, b, c, z, o, m, f = _on_heap(4)
    assert (a.shape, b.shape, c.shape, z.shape, o.shape, m.shape, f.shape) == ((4,), (4, 3), (2, 4, 4), (4,), (4, 2), (4,), (2, 2))
    assert (a.dtype, z.dtype, m.dtype) == (np.float64, np.bool_, np.int64)
    assert all(x.flags.c_contiguous and x.flags.writeable for x in (a, b, c, z, o, m, f))
    assert not z.any() and o.all() and (m == -1).all() and np.isnan(f).all()
    b[:] = 7.0
    del a, c
    _on_heap(4)  # (memory freed and made again must not be b's)
    assert (b == 7.0).all()


def test_np_empty_needs_reference_counting_and_empty_does_not():
    """What the stack arrays are for: a kernel without reference counting cannot call np.empty."""

    @njit(_nrt=False)
    def with_np_empty(n):
        return np.empty(n).shape[0]

    @njit(_nrt=False)
    def with_empty(n):
        return empty(n, F8).shape[0]

    assert with_empty(3) == 3
    with pytest.raises(NumbaError, match="NRT required|returning of array"):
        with_np_empty(3)


def test_a_shape_must_be_integers():
    @njit
    def float_shape(x):
        return empty(x, F8)

    with pytest.raises(NumbaError):
        float_shape(2.5)


def test_scratch_made_from_python_has_the_loops_layout_and_initial_values():
    """A package constructor called from Python: the arrays, and their first values, that the loop makes on its stack."""
    solver = Dop853()
    tab = solver.tableau()
    sc = kn.new_scratch(tab, solver.n_sub)
    n_stages = tab.b.shape[0]
    assert sc.K.shape == (n_stages, sc.ytmp.shape[0])
    assert sc.G.shape[0] == solver.n_sub + 2
    assert not sc.arm.any() and not sc.mask.any()
    assert np.isnan(sc.wk.seat).all()
    # the dense weights of the interior samples: at theta = j/(n_sub+1) the weights sum to theta
    # (the dense output of y' = 1 from y = 0 over a unit step is theta)
    for j in range(1, solver.n_sub + 1):
        assert sc.wsub[j - 1].sum() == pytest.approx(j / (solver.n_sub + 1.0), abs=1e-13)
