"""A new controller in one file: computed-torque PD for the 2-link arm.

    tau = M(q) (q_r'' + Kd (q_r' - q') + Kp (q_r - q)) + C(q, q') q' + G(q) - tau_e

Run it next to the paper's controller:

    fixedtime compare arm-admittance/fig2 --controllers nsft,tsm,ct-pd \
        --plugin docs/examples/computed_torque_pd.py
"""

from __future__ import annotations

from fixedtime.core.pytree import pytree_dataclass
from fixedtime.core.validate import positive
from fixedtime.plants.arm2 import ArmParams, coriolis_matrix, gravity_vector, mass_matrix
from fixedtime.scenarios import schema
from fixedtime.scenarios.registry import ControllerSpec, Param, register_controller


@pytree_dataclass
class ComputedTorquePD:
    model: ArmParams = ArmParams()  # the controller's model of the arm
    kp: float = 100.0  # 1/s^2
    kd: float = 20.0  # 1/s

    def __post_init__(self) -> None:
        positive("kp", self.kp)
        positive("kd", self.kd)

    def init(self, t0, y0, ref0):
        return ()  # stateless

    def output(self, t, z, y, ref):
        e, edot = ref.q - y.q, ref.qdot - y.qdot
        a = ref.qddot + self.kd * edot + self.kp * e
        p = self.model
        tau = mass_matrix(p, y.q) @ a + coriolis_matrix(p, y.q, y.qdot) @ y.qdot
        tau = tau + gravity_vector(p, y.q) - y.tau_e
        return tau, {"e_pd": e}

    def derivative(self, t, z, y, ref, u_applied):
        return ()


register_controller(
    ControllerSpec(
        name="ct-pd",
        family="arm2",  # available on every arm scenario
        build=lambda v, ctx: ComputedTorquePD(model=ctx["model"], kp=v["kp"], kd=v["kd"]),
        params={
            "kp": Param(100.0, "1/s^2", "example", "proportional gain", schema.positive()),
            "kd": Param(20.0, "1/s", "example", "derivative gain", schema.positive()),
        },
        description="computed-torque PD (docs/extending.md example)",
    )
)
