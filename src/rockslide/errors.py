"""Errors for bad input: each names the parameter, its value and what is allowed."""

from __future__ import annotations

import math


class ParameterError(ValueError):
    """A parameter has a value outside what is allowed."""

    def __init__(self, name: str, value, allowed: str):
        self.name = name
        self.value = value
        self.allowed = allowed
        super().__init__(f"{name} = {value!r} is not allowed: expected {allowed}")


class SweepError(RuntimeError):
    """A sweep cannot go on (its workers are lost, its scheduler does not answer).

    The rows finished so far are kept in the store; the same command resumes.
    """


def _number(name, value):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(name, value, "a number") from None
    return v


def check_finite(name: str, value) -> float:
    v = _number(name, value)
    if not math.isfinite(v):
        raise ParameterError(name, value, "a finite number")
    return v


def check_positive(name: str, value) -> float:
    v = _number(name, value)
    if not (math.isfinite(v) and v > 0.0):
        raise ParameterError(name, value, "a finite number > 0")
    return v


def check_nonnegative(name: str, value) -> float:
    v = _number(name, value)
    if not (math.isfinite(v) and v >= 0.0):
        raise ParameterError(name, value, "a finite number >= 0")
    return v


def check_range(name: str, value, lo: float, hi: float) -> float:
    v = _number(name, value)
    if not (math.isfinite(v) and lo <= v <= hi):
        raise ParameterError(name, value, f"a number in [{lo}, {hi}]")
    return v
