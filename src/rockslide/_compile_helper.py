"""The first compilation on two cores: a second process compiles the kernels that head the longest chain.

:func:`rockslide._cache.ensure_fresh_cache` starts this module (``python -m
rockslide._compile_helper``) when it has cleared the on-disk cache.  Numba
compiles a kernel's callees before the kernel, so the compiled hybrid loop
waits on its longest chain of callees: the rates, the stepping kernel
``advance`` and the event kernels (``locate_first`` and the event values).
This process compiles that chain (``advance``, then ``locate_first``
unless the package's process has it, for the types of the reference
loop's calls, which the compiled loop's calls share), while the package's
process compiles the impact laws, the switches and the events text, then,
while it waits on ``advance``, ``locate_first`` (:func:`share_the_chain`);
the compiled loop's own work (its lowering, and LLVM over the code of
every kernel below it) comes last, in the package's process.  The kernels
of the chain are those the compiled loop links (``python="apart"``, see
:mod:`rockslide._jit`): a reference run here would compile their Python
entries, which the package's run does not use.
Each kernel is compiled by one of the two (:mod:`rockslide._claims`), and
loaded by the other from Numba's on-disk cache.  Nothing here is needed
for correctness: a run that finds a kernel not yet cached compiles it
itself.  A process that clears the cache again (the sources changed)
first ends a helper still running, which would otherwise save kernels of
the old sources.
"""

from __future__ import annotations


def _compile_stepping(model, exc, which: slice) -> None:
    """Compile the stepping kernels ``which`` (of ``advance``, ``locate_first``) for the types of the
    reference loop's calls (nothing is run)."""
    import numba

    from .integrate.hybrid import _make_run

    # (any valid run: only the types of its arguments matter here)
    run = _make_run(model, exc, 1.0, "adaptive", None, None, None, None, 0.01, 1e-6, 1e-12, "python", None, None, None, False)
    for kernel, args in run.stepping_calls()[which]:
        kernel.compile(tuple(numba.typeof(a) for a in args))


def compile_longest_chain(model, exc) -> None:
    """Compile ``advance`` and ``locate_first`` for the types of the reference loop's calls (nothing is run)."""
    _compile_stepping(model, exc, slice(None))


def share_the_chain() -> None:
    """In the package's process, as it starts the helper: compile ``locate_first`` while it waits on
    the helper's ``advance``.

    The package's process meets ``advance`` once it has compiled the impact laws
    and the switches, and would wait idle until the helper has compiled it; the
    helper would then compile ``locate_first``, which nothing else waits on.
    Done in that wait instead, it is off the end of the chain.  (Called while
    the package is imported, before any kernel: ``advance`` is named here.)
    """
    from ._claims import while_waiting_on

    def job() -> None:
        from . import Sine, preset

        _compile_stepping(preset("nozaki2009"), Sine(11.0, 1.2), slice(1, 2))

    while_waiting_on(ADVANCE, job)


#: the claim name (module and name) of the helper's head kernel, ``rockslide.integrate.kernel.advance``
ADVANCE = "rockslide.integrate.kernel.advance"


def main() -> None:
    from . import Sine, preset
    from ._cache import helper_done

    try:
        compile_longest_chain(preset("nozaki2009"), Sine(11.0, 1.2))
    finally:
        helper_done()


if __name__ == "__main__":
    main()
