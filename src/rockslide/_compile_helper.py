"""The first compilation on two cores: a second process compiles what the first run needs last.

:func:`rockslide._cache.ensure_fresh_cache` starts this module (``python -m
rockslide._compile_helper``) when it has cleared the on-disk cache.  The
compiled hybrid loop is compiled front to back: the switch, the impact laws
and the choice of the next state first, the stepping and event kernels
(``advance``, ``locate_first``) and the series' forces last.  The reference
loop (``engine="python"``) calls those first, so this process, running one
short reference run, compiles them while the first run compiles the rest;
through Numba's on-disk cache the first run then loads them instead of
compiling them again.  Nothing here is needed for correctness: a run that
finds them not yet cached compiles them itself.  A process that clears the
cache again (the sources changed) first ends a helper still running, which
would otherwise save kernels of the old sources.
"""

from __future__ import annotations


def main() -> None:
    from . import Sine, preset, simulate
    from ._cache import helper_done

    try:
        simulate(preset("nozaki2009"), Sine(11.0, 1.2), 1.0, engine="python")
    finally:
        helper_done()


if __name__ == "__main__":
    main()
