"""The parameter schema: every key of every scenario and controller typed and checked
before any block is built, with our message (key, expected, unit, value, source)."""

from __future__ import annotations

import json
import math
import os

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fixedtime.core.validate import ParameterError
from fixedtime.scenarios import schema
from fixedtime.scenarios.registry import (
    SCENARIOS,
    all_params,
    controllers_for,
    load_builtin,
    prepare,
    resolve,
)
from fixedtime.settings import SettingError, parse_value

load_builtin()


def _keys() -> list[tuple[str, str, str]]:
    """(scenario, controller, key) for every key; scenario keys once per scenario (with
    its default controller), controller keys once per (scenario, controller)."""
    out = []
    for sid, sc in sorted(SCENARIOS.items()):
        out += [(sid, sc.default_controller, k) for k in sc.params]
        for name, spec in sorted(controllers_for(sc).items()):
            out += [(sid, name, f"{name}.{k}") for k in spec.params]
    return out


KEYS = _keys()
BAD = ["abc", None, [1.0] * 9, math.nan, math.inf, -math.inf, -1e300, {"a": 1}, True, []]


def test_every_key_has_a_rule_its_default_meets():
    assert len(KEYS) > 300
    for sid, ctrl, key in KEYS:
        p = all_params(SCENARIOS[sid], ctrl)[key]
        rule = p.rule  # a string default without a declared choice raises here
        assert rule.check(key, p.value, p.unit) is not None, (sid, key)
        assert rule.expected()


@pytest.mark.parametrize("sid,ctrl,key", KEYS, ids=[f"{s}:{k}" for s, _, k in KEYS])
def test_bad_values_are_refused_with_our_message(sid, ctrl, key):
    """Each wrong type, shape, NaN, infinity and huge value is refused by the schema (a
    SettingError naming the key) or, if the rule admits it, refused by a physics rule of
    a block (ParameterError/SettingError) or built without error; never a traceback."""
    p = all_params(SCENARIOS[sid], ctrl)[key]
    n = len(p.value) if isinstance(p.value, tuple) else 1
    shaped = [[math.nan] * n, ["a"] * n, [-1e300] * n, [[1.0]] * n, [None] * n]
    for bad in BAD + shaped:
        try:
            values = resolve(SCENARIOS[sid], ctrl, {key: bad})
        except SettingError as exc:
            assert str(exc).startswith(f"{key}: expected "), str(exc)
            continue
        # admitted by the schema: only values of the right type get this far
        assert bad is not None and not isinstance(bad, (str, dict)), (key, bad)
        assert not (isinstance(bad, float) and math.isnan(bad)), (key, "NaN accepted")
        assert bad not in shaped[:2] + shaped[3:], (key, bad)
        if isinstance(bad, float) and math.isinf(bad):
            assert not p.rule.finite, (key, "inf accepted by a finite key")
        assert key in values
        try:
            prepare(sid, ctrl, {key: bad})
        except (SettingError, ParameterError):
            pass


def test_the_message_names_key_rule_unit_and_value():
    sc = SCENARIOS["arm-admittance/fig2"]
    with pytest.raises(SettingError) as exc:
        resolve(sc, "nsft", {"dt": parse_value("abc")})
    assert str(exc.value) == 'dt: expected a real > 0 (s), got "abc"'
    with pytest.raises(SettingError, match=r"q0: expected a vector of 2 reals \(rad\), got"):
        resolve(sc, "nsft", {"q0": [1.0, 2.0, 3.0]})
    with pytest.raises(SettingError, match=r"component 1 is wrong"):
        resolve(sc, "nsft", {"nsft.K1": [1.0, -1.0]})
    with pytest.raises(SettingError, match=r'one of "paper", "none"'):
        resolve(sc, "nsft", {"disturbance": "Paper"})


def test_values_are_normalised_and_ints_accepted_for_reals():
    sc = SCENARIOS["arm-admittance/fig2"]
    v = resolve(sc, "tsm", {"q0": [1, 2], "t_final": 2, "tsm.p": 7})
    assert v["q0"] == (1.0, 2.0) and isinstance(v["q0"][0], float)
    assert isinstance(v["t_final"], float) and v["tsm.p"] == 7 and isinstance(v["tsm.p"], int)
    with pytest.raises(SettingError, match="tsm.p: expected an odd integer"):
        resolve(sc, "tsm", {"tsm.p": 4})
    with pytest.raises(SettingError, match="tsm.p: expected an odd integer"):
        resolve(sc, "tsm", {"tsm.p": 5.0})


@pytest.mark.parametrize(
    "spec,good,bad",
    [
        (schema.positive(), [1e-9, 3, 1e300], [0, -1, math.inf, "1", True]),
        (schema.real(ge=0, lt=1), [0, 0.999], [1, -1e-12]),
        (schema.positive(finite=False), [math.inf, 2.0], [0, -math.inf, math.nan]),
        (schema.odd(), [1, 3, 17], [0, 2, -3, 3.0]),
        (schema.integer(ge=1, le=4), [1, 4], [0, 5, 2.5]),
        (schema.boolean(), [True, False], [0, 1, "true"]),
        (schema.choice("a", "b"), ["a", "b"], ["c", 1, None]),
        (schema.vector(3, gt=0), [[1, 2, 3], (1.0, 2.0, 3.0)], [[1, 2], [1, 2, 0], [[1, 2, 3]]]),
        (schema.reals(min_len=2), [[1, 2], [1, 2, 3, 4]], [[1], [], 1.0]),
        (schema.vectors(2), [[[1, 2]], [[1, 2], [3, 4]]], [[[1, 2, 3]], [1, 2], []]),
        (schema.any_of(schema.integer(ge=1, le=4), schema.choice("all")), [2, "all"], [0, "x"]),
    ],
)
def test_each_kind_accepts_and_refuses(spec, good, bad):
    for v in good:
        spec.check("k", v)
    for v in bad:
        with pytest.raises(SettingError, match="^k: expected "):
            spec.check("k", v)


def test_json_schema_is_json_and_states_the_rule():
    rule = schema.vector(2, gt=0, source="eq. 20")
    js = rule.json_schema()
    json.dumps(js)
    assert js["type"] == "array" and js["minItems"] == js["maxItems"] == 2
    assert js["items"]["exclusiveMinimum"] == 0 and "eq. 20" in js["description"]


_json = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**6), 10**6)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=5),
    lambda children: (
        st.lists(children, max_size=10) | st.dictionaries(st.text(max_size=3), children, max_size=3)
    ),
    max_leaves=20,
)


@settings(
    max_examples=int(os.environ.get("SCHEMA_EXAMPLES", "300")),  # 4000 pass locally
    deadline=None,
    derandomize=bool(os.environ.get("CI")),  # CI: the same examples every run
    suppress_health_check=[HealthCheck.too_slow],
)
@given(st.sampled_from(KEYS), _json)
def test_any_json_value_is_refused_or_built(case, value):
    """Property: any JSON value for any key is refused with our message or built."""
    sid, ctrl, key = case
    try:
        prepare(sid, ctrl, {key: value})
    except (SettingError, ParameterError):
        pass
