"""The mix-ins that supply parts of the block contract from the part a block defines."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from fixedtime.controllers.contract import OutputFromRate, OutputFromUpdate, StatelessController
from fixedtime.controllers.tsm import TSMGains, tsm_errors, tsm_surface
from fixedtime.core.pytree import pytree_dataclass
from fixedtime.references.base import TrajectoryReference


@pytree_dataclass
class _Gain(StatelessController):
    k: float = 2.0

    def output(self, t, z, y, ref):
        return -self.k * (y - ref), {"e": y - ref}


class _Fused:
    """u = -z y; the state method gives (z, u_applied) so the test sees both arguments."""

    def _fused(self, t, z, y, ref):
        u = -z * y
        return u, {"u": u}, lambda u_applied: (z + t, u_applied)


class _Rate(_Fused, OutputFromRate):
    def output_and_rate(self, t, z, y, ref):
        return self._fused(t, z, y, ref)


class _Update(_Fused, OutputFromUpdate):
    def output_and_update(self, t, z, y, ref):
        return self._fused(t, z, y, ref)


def test_stateless_controller_has_no_state() -> None:
    c = _Gain()
    assert c.init(0.0, 1.0, 0.0) == ()
    assert c.derivative(0.0, (), 1.0, 0.0, 5.0) == ()
    u, sig = c.output(0.0, (), 3.0, 1.0)
    assert u == -4.0 and sig == {"e": 2.0}


def test_fused_mixins_split_output_and_state() -> None:
    for block, state in ((_Rate(), "derivative"), (_Update(), "update")):
        u, sig = block.output(1.0, 2.0, 3.0, None)
        assert u == -6.0 and sig == {"u": -6.0}
        assert getattr(block, state)(1.0, 2.0, 3.0, None, 7.0) == (3.0, 7.0)
    assert not hasattr(_Rate(), "update") and not hasattr(_Update(), "derivative")


@pytree_dataclass
class _Line(TrajectoryReference):
    slope: float = 2.0

    def trajectory(self, t):
        return self.slope * t

    def reference_signals(self, ref):
        return {"r": ref}


def test_trajectory_reference_is_its_trajectory_without_state() -> None:
    r = _Line()
    assert r.init(0.0, None) == () and r.derivative(0.0, (), None) == ()
    ref, sig = r.output(1.5, (), None)
    assert ref == 3.0 and sig == {"r": 3.0}


def test_tsm_errors_are_the_tracking_errors_and_surface() -> None:
    g = TSMGains()
    x, xd, xr, xdr = (jnp.array(v) for v in ([0.3, -0.2], [0.1, 0.4], [0.0, 0.1], [0.2, 0.0]))
    e, edot, s = tsm_errors(g, x, xd, xr, xdr)
    np.testing.assert_array_equal(e, x - xr)
    np.testing.assert_array_equal(edot, xd - xdr)
    np.testing.assert_array_equal(s, tsm_surface(g, x - xr, xd - xdr))
