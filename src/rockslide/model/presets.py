"""Named models: ``nozaki2009`` (Table 1 of the paper) and ``housner-block``."""

from __future__ import annotations

import functools
import inspect
import math
from collections.abc import Callable

from ..errors import ParameterError, check_finite, check_positive
from .body import Body, Model, Site
from .profiles import Arc, Line, Point


def nozaki2009(
    slide=True, M=18e3, I=1.7e4, x0=0.7, y0=1.2, phi=0.5, r=1.3e-2, mu=0.3, mu0=0.7, g=9.81,
    R=1.4, impact="ratio:1.0", pivot="bilateral", moment="exact", face=1.0, overturn="static",
    fall_angle=math.pi / 2,
):  # fmt: skip
    """The paper's body: inclined lines at A and B resting on arcs of radius r.

    Site A: body line through ``(+x0, -y0)``, tangent ``(cos phi, sin phi)``;
    site B: through ``(-x0, -y0)``, tangent ``(cos phi, -sin phi)``.  Each
    base arc is centred at ``rho' - r n'`` so that it touches the line at P0.
    Each line is a finite face reaching ``face`` (m) either side of P0 (the
    paper gives no extent; its study reaches 0.84 m, so the default 1 m
    leaves it unchanged).  Base frame: G at rest at ``(0, y0)``.
    """
    for name, v in (("x0", x0), ("y0", y0), ("r", r), ("face", face)):
        check_positive(name, v)
    if not (math.isfinite(phi) and 0.0 <= phi < math.pi / 2):
        raise ParameterError("phi", phi, "an angle in [0, pi/2) rad")
    sites = []
    for name, sx, tx, ty in (("A", 1.0, math.cos(phi), math.sin(phi)), ("B", -1.0, math.cos(phi), -math.sin(phi))):
        body_line = Line(sx * x0, -y0, tx, ty, -face, face)
        nx, ny = body_line.normal  # inward normal
        # base frame: P0 at (sx x0, 0); the arc centre is r below P0 along -n'
        base = Arc(sx * x0 - r * nx, 0.0 - r * ny, r)
        sites.append(Site(name, body_line, base))
    return Model(
        Body(M, I), tuple(sites), rest=(0.0, y0), mu=mu, mu0=mu0, g=g, impact=impact, pivot=pivot,
        slide=slide, moment=moment, R=R, overturn=overturn, fall_angle=fall_angle, name="nozaki2009",
        params={"x0": x0, "y0": y0, "phi": phi, "r": r, "R": R, "face": face},
    )  # fmt: skip


def housner_block(
    slide=True, b=0.7, h=1.2, M=18e3, I=None, mu=1.0, mu0=1.0, g=9.81, impact="housner", pivot="free-flight",
    moment="exact", overturn="static", fall_angle=math.pi / 2,
):  # fmt: skip
    """Uniform rectangular block, half-width ``b``, half-height ``h``, on flat ground.

    ``I = M (b^2 + h^2) / 3`` unless given.  Base frame: ground ``Y = 0``,
    G at rest at ``(0, h)``.
    """
    check_positive("b", b)
    check_positive("h", h)
    check_positive("M", M)
    if I is None:
        I = M * (b * b + h * h) / 3.0
    ground = Line(0.0, 0.0, 1.0, 0.0)
    sites = (Site("A", Point(b, -h), ground), Site("B", Point(-b, -h), ground))
    return Model(
        Body(M, I), sites, rest=(0.0, h), mu=mu, mu0=mu0, g=g, impact=impact, pivot=pivot, slide=slide,
        moment=moment, R=math.hypot(b, h), overturn=overturn, fall_angle=fall_angle, name="housner-block",
        params={"b": b, "h": h},
    )  # fmt: skip


def rounded_block(
    slide=True, b=0.7, h=1.2, rc=0.05, M=18e3, I=None, mu=1.0, mu0=1.0, g=9.81, impact="housner",
    pivot="free-flight", moment="exact", overturn="static", fall_angle=math.pi / 2,
):  # fmt: skip
    """Uniform block (half-width ``b``, half-height ``h``) whose bottom corners are arcs of radius ``rc``.

    Each corner arc is centred ``rc`` inside the block's corner and rolls on
    flat ground; ``I = M (b^2 + h^2) / 3`` unless given (the rounding is
    not taken off the mass).  G at rest at ``(0, h)``.
    """
    check_positive("b", b)
    check_positive("h", h)
    check_positive("rc", rc)
    check_positive("M", M)
    if not rc < min(b, h):
        raise ParameterError("rc", rc, f"a corner radius below min(b, h) = {min(b, h):g} m")
    if I is None:
        I = M * (b * b + h * h) / 3.0
    ground = Line(0.0, 0.0, 1.0, 0.0)
    sites = (Site("A", Arc(b - rc, -h + rc, rc), ground), Site("B", Arc(-b + rc, -h + rc, rc), ground))
    return Model(
        Body(M, I), sites, rest=(0.0, h), mu=mu, mu0=mu0, g=g, impact=impact, pivot=pivot, slide=slide,
        moment=moment, R=math.hypot(b - rc, h), overturn=overturn, fall_angle=fall_angle, name="rounded-block",
        params={"b": b, "h": h, "rc": rc},
    )  # fmt: skip


PRESETS: dict[str, Callable[..., Model]] = {"nozaki2009": nozaki2009, "housner-block": housner_block, "rounded-block": rounded_block}


def preset(name: str, slide: bool = True, **overrides) -> Model:
    """A named model; keyword overrides change any of its parameters."""
    if name not in PRESETS:
        raise ParameterError("preset", name, "one of " + ", ".join(PRESETS))
    allowed = preset_parameters(name)
    defaults = _signature(name)
    clean = {}
    for key, value in overrides.items():
        if key not in allowed:
            if key == "slide":
                raise ParameterError("slide", value, "the model chosen with --model slide|no-slide (slide=True/False in Python)")
            raise ParameterError("parameter", key, f"a parameter of {name}: " + ", ".join(allowed))
        default = defaults[key].default
        if (isinstance(default, (int, float)) and not isinstance(default, bool)) or (key == "I" and value is not None):
            # a numeric parameter: a finite number, named when it is not
            value = check_finite(key, value)
        clean[key] = value
    return PRESETS[name](slide=slide, **clean)


@functools.cache
def _signature(name: str):
    # read once per preset: a sweep builds its model for every run
    return inspect.signature(PRESETS[name]).parameters


def preset_parameters(name: str) -> list[str]:
    """Names of the parameters a preset accepts as overrides."""
    if name not in PRESETS:
        raise ParameterError("preset", name, "one of " + ", ".join(PRESETS))
    return [p for p in _signature(name) if p != "slide"]
