"""What a settable key accepts: kind, shape, bounds, finiteness and the rule's source.

A :class:`Spec` is data. :meth:`Spec.check` validates a value given on the command line,
in a settings file, by a sampler or a grid (with a strict pydantic ``TypeAdapter``: no
string-to-number coercion, booleans are not numbers, NaN and infinities refused unless
the key allows them) and returns it normalised (lists to tuples, integers to floats for
real keys), or raises :class:`~fixedtime.settings.SettingError` naming the key, what was
expected, its unit, the value and the source of the rule::

    dt: expected a real > 0 (s), got "abc"

:meth:`Spec.json_schema` is the JSON Schema of the same rule, for forms and grids
(``fixedtime params ID --json``). Physics rules that relate several values (eq. 11,
Lemma 2, ...) stay in the blocks' ``__post_init__``; types, shapes and one-value bounds
are the schema's job.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import cached_property
from typing import Annotated, Any, Literal, Union

from pydantic import Field, Strict, TypeAdapter, ValidationError

from fixedtime.settings import SettingError

KINDS = ("real", "integer", "odd", "bool", "choice", "vector", "reals", "vectors", "any_of")


def _fmt(x: float) -> str:
    return f"{x:g}"


@dataclass(frozen=True)
class Spec:
    """One key's rule. ``kind`` is one of :data:`KINDS`; ``n`` the length of a vector
    (``vector``, and the rows of ``vectors``: a list of n-vectors of any count);
    ``gt``/``ge``/``lt``/``le`` bound every element; ``finite=False`` admits +-inf."""

    kind: str
    n: int | None = None
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    finite: bool = True
    choices: tuple[str | float, ...] = ()
    members: tuple[Spec, ...] = ()
    min_len: int = 1
    source: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"Spec kind must be one of {KINDS}, got {self.kind!r}")
        if self.kind in ("vector", "vectors") and (self.n is None or self.n < 1):
            raise ValueError(f"a {self.kind} Spec needs its length n >= 1")

    # ------------------------------------------------------------------ description
    def _bounds(self) -> str:
        lo = (f"> {_fmt(self.gt)}", "(") if self.gt is not None else None
        lo = lo or ((f">= {_fmt(self.ge)}", "[") if self.ge is not None else None)
        hi = (f"< {_fmt(self.lt)}", ")") if self.lt is not None else None
        hi = hi or ((f"<= {_fmt(self.le)}", "]") if self.le is not None else None)
        if lo and hi:
            a = self.gt if self.gt is not None else self.ge
            b = self.lt if self.lt is not None else self.le
            return f" in {lo[1]}{_fmt(a)}, {_fmt(b)}{hi[1]}"
        if lo or hi:
            return " " + (lo or hi)[0]
        return ""

    def _element(self, plural: bool = False) -> str:
        word = {"real": "real", "integer": "integer", "odd": "odd integer"}.get(self.kind, "real")
        if self.kind in ("vector", "reals", "vectors"):
            word = "real"
        word = word + ("s" if plural else "")
        inf = "" if self.finite else " (inf allowed)"
        return f"{word}{self._bounds()}{inf}"

    def expected(self) -> str:
        """In words: ``a real > 0``, ``a vector of 3 reals in (0, 1)``, ..."""
        k = self.kind
        if k in ("real", "integer"):
            return f"a{'n' if k == 'integer' else ''} {self._element()}"
        if k == "odd":
            return f"an {self._element()}"
        if k == "bool":
            return "true or false"
        if k == "choice":
            names = [json.dumps(c) for c in self.choices]
            return names[0] if len(names) == 1 else "one of " + ", ".join(names)
        if k == "vector":
            return f"a vector of {self.n} {self._element(plural=True)}"
        if k == "reals":
            return f"a list of at least {self.min_len} {self._element(plural=True)}"
        if k == "vectors":
            return f"a list of at least {self.min_len} vectors of {self.n} " + self._element(
                plural=True
            )
        return " or ".join(m.expected() for m in self.members)

    # ------------------------------------------------------------------ validation
    def _number(self) -> Any:
        bounds = {k: getattr(self, k) for k in ("gt", "ge", "lt", "le")}
        bounds = {k: v for k, v in bounds.items() if v is not None}
        if self.kind in ("integer", "odd"):
            return Annotated[int, Strict(), Field(**bounds)]
        return Annotated[float, Strict(), Field(allow_inf_nan=not self.finite, **bounds)]

    def _type(self) -> Any:
        k = self.kind
        if k in ("real", "integer", "odd"):
            return self._number()
        if k == "bool":
            return Annotated[bool, Strict()]
        if k == "choice":
            return Literal[self.choices]
        if k == "vector":
            return Annotated[
                tuple[self._number(), ...], Field(min_length=self.n, max_length=self.n)
            ]
        if k == "reals":
            return Annotated[tuple[self._number(), ...], Field(min_length=self.min_len)]
        if k == "vectors":
            row = Annotated[tuple[self._number(), ...], Field(min_length=self.n, max_length=self.n)]
            return Annotated[tuple[row, ...], Field(min_length=self.min_len)]
        return Union[tuple(m._type() for m in self.members)]  # noqa: UP007

    @cached_property
    def adapter(self) -> TypeAdapter:
        return TypeAdapter(self._type())

    def check(self, key: str, value: Any, unit: str = "") -> Any:
        """The value normalised, or :class:`SettingError` with the key, rule and source."""
        try:
            out = self.adapter.validate_python(_tuples(value))
        except (ValidationError, RecursionError) as exc:
            raise SettingError(self.message(key, value, unit, exc)) from None
        if self.kind == "odd" and out % 2 != 1:
            raise SettingError(self.message(key, value, unit))
        return out

    def message(self, key: str, value: Any, unit: str = "", exc: Exception | None = None) -> str:
        units = f" ({unit})" if unit and unit not in ("1", "") else ""
        where = ""
        if isinstance(exc, ValidationError) and self.kind in ("vector", "reals", "vectors"):
            loc = [e["loc"] for e in exc.errors() if e["loc"]]
            if loc:
                where = f" (component {', '.join(str(i) for i in loc[0])} is wrong)"
        source = f"; {self.source}" if self.source else ""
        return f"{key}: expected {self.expected()}{units}, got {_show(value)}{where}{source}"

    def json_schema(self) -> dict[str, Any]:
        schema = dict(self.adapter.json_schema())
        schema["description"] = self.expected() + (f"; {self.source}" if self.source else "")
        return schema

    def describe(self) -> dict[str, Any]:
        """The rule as plain data: kind, length, bounds, choices, source, JSON Schema."""
        out: dict[str, Any] = {"kind": self.kind, "expected": self.expected()}
        for k in ("n", "gt", "ge", "lt", "le"):
            if getattr(self, k) is not None:
                out[k] = getattr(self, k)
        if self.kind in ("real", "vector", "reals", "vectors"):
            out["finite"] = self.finite
        if self.choices:
            out["choices"] = list(self.choices)
        if self.members:
            out["any_of"] = [m.describe() for m in self.members]
        if self.source:
            out["source"] = self.source
        out["json_schema"] = self.json_schema()
        return out


def _tuples(value: Any, depth: int = 0) -> Any:
    if isinstance(value, list) and depth < 4:
        return tuple(_tuples(v, depth + 1) for v in value)
    return value


def _show(value: Any) -> str:
    try:
        text = json.dumps(value, allow_nan=True)
    except (TypeError, ValueError):
        text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


# ---------------------------------------------------------------------- constructors
def real(**bounds: Any) -> Spec:
    """A real (float; an integer is accepted and converted)."""
    return Spec("real", **bounds)


def positive(source: str = "", finite: bool = True) -> Spec:
    return Spec("real", gt=0.0, source=source, finite=finite)


def nonnegative(source: str = "") -> Spec:
    return Spec("real", ge=0.0, source=source)


def integer(**bounds: Any) -> Spec:
    return Spec("integer", **bounds)


def odd(source: str = "") -> Spec:
    """A positive odd integer (the exponent ratios of the papers' tables)."""
    return Spec("odd", ge=1, source=source)


def boolean(source: str = "") -> Spec:
    return Spec("bool", source=source)


def choice(*choices: str | float, source: str = "") -> Spec:
    """One of the given strings (or numbers, e.g. a sign: ``choice(-1.0, 1.0)``)."""
    return Spec("choice", choices=tuple(choices), source=source)


def vector(n: int, **bounds: Any) -> Spec:
    return Spec("vector", n=n, **bounds)


def reals(min_len: int = 1, **bounds: Any) -> Spec:
    """A list of reals of any length >= ``min_len`` (one trial per entry, set points, ...)."""
    return Spec("reals", min_len=min_len, **bounds)


def vectors(n: int, min_len: int = 1, **bounds: Any) -> Spec:
    """A list of ``n``-vectors of any count >= ``min_len``."""
    return Spec("vectors", n=n, min_len=min_len, **bounds)


def any_of(*members: Spec, source: str = "") -> Spec:
    return Spec("any_of", members=tuple(members), source=source)


def infer(value: Any) -> Spec:
    """The loosest rule a default implies: its type and shape, finite, no bounds.
    Strings cannot be inferred (their choices must be declared)."""
    if isinstance(value, bool):
        return boolean()
    if isinstance(value, int):
        return integer()
    if isinstance(value, float):
        return real(finite=math.isfinite(value))
    if isinstance(value, (tuple, list)) and value:
        if all(isinstance(v, (tuple, list)) for v in value):
            return vectors(len(value[0]))
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            return vector(len(value))
    raise TypeError(f"cannot infer a Spec from the default {value!r}: declare one")
