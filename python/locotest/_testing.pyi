"""
Test hooks of locotest (not part of its API): golden replay, controller probe, building blocks.
"""
from __future__ import annotations
import collections.abc
import locotest._core
import typing
__all__: list[str] = ['evaluate_controller_instant']
class _ControllerProbe:
    def __init__(self, character_path: str, controller_path: str) -> None:
        ...
    def compute(self, bodies: collections.abc.Sequence[typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(13)"]], contacts: collections.abc.Sequence[tuple[typing.SupportsInt | typing.SupportsIndex, typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(3)"], typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(3)"]]]) -> list[typing.Annotated[list[float], "FixedSize(3)"]]:
        ...
    def post_step(self, bodies: collections.abc.Sequence[typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(13)"]], contacts: collections.abc.Sequence[tuple[typing.SupportsInt | typing.SupportsIndex, typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(3)"], typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(3)"]]], dt: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    def reset(self, bodies: collections.abc.Sequence[typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(13)"]]) -> None:
        ...
    @property
    def cycle(self) -> int:
        ...
    @property
    def cycle_duration(self) -> float:
        ...
    @cycle_duration.setter
    def cycle_duration(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def desired_heading(self) -> float:
        ...
    @property
    def heading(self) -> float:
        ...
    @heading.setter
    def heading(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def heading_now(self) -> float:
        ...
    @property
    def phase(self) -> float:
        ...
    @property
    def speed(self) -> float:
        ...
    @speed.setter
    def speed(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def stance(self) -> int:
        ...
    @property
    def state_duration(self) -> float:
        ...
    @property
    def step_width(self) -> float:
        ...
    @step_width.setter
    def step_width(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def turning(self) -> bool:
        ...
def _bind_controller(character_path: str, json_text: str) -> int:
    """
    Builds a WalkController from a character file and controller JSON text (validation only); returns n_joints.
    """
def _catmull_rom(knots: collections.abc.Sequence[tuple[typing.SupportsFloat | typing.SupportsIndex, typing.SupportsFloat | typing.SupportsIndex]], t: typing.SupportsFloat | typing.SupportsIndex) -> float:
    ...
def _fuzzy_range(x: typing.SupportsFloat | typing.SupportsIndex, a: typing.SupportsFloat | typing.SupportsIndex, b: typing.SupportsFloat | typing.SupportsIndex, c: typing.SupportsFloat | typing.SupportsIndex, e: typing.SupportsFloat | typing.SupportsIndex) -> float:
    ...
def _heading(q_wxyz: typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(4)"]) -> tuple[typing.Annotated[list[float], "FixedSize(4)"], float]:
    """
    (heading quaternion wxyz, heading angle) of an orientation.
    """
def _ip_step(v: typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(3)"], h: typing.SupportsFloat | typing.SupportsIndex) -> typing.Annotated[list[float], "FixedSize(3)"]:
    ...
def _linear_interp(knots: collections.abc.Sequence[tuple[typing.SupportsFloat | typing.SupportsIndex, typing.SupportsFloat | typing.SupportsIndex]], t: typing.SupportsFloat | typing.SupportsIndex) -> float:
    ...
def _load_controller(path: str) -> dict:
    ...
def _parse_controller(json_text: str, source: str = '<text>') -> dict:
    ...
def _pd_batch(parent: collections.abc.Sequence[typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(4)"]], child: collections.abc.Sequence[typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(4)"]], q_d: collections.abc.Sequence[typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(4)"]], omega_world: collections.abc.Sequence[typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(3)"]], omega_d_child: collections.abc.Sequence[typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(3)"]], kp: collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], kd: collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], torque_limit: collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], scale: collections.abc.Sequence[typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(3)"]], strength: collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex]) -> list[typing.Annotated[list[float], "FixedSize(3)"]]:
    """
    The controller's batched PD law over joints: world torques from world orientations (wxyz), the desired
    child-in-parent rotation, the world relative angular velocity and the desired one in the child frame.
    """
def _pd_torque(q_r: typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(4)"], q_d: typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(4)"], omega_r: typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(3)"], omega_d: typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(3)"], kp: typing.SupportsFloat | typing.SupportsIndex, kd: typing.SupportsFloat | typing.SupportsIndex, torque_limit: typing.SupportsFloat | typing.SupportsIndex, scale: typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(3)"] = [1.0, 1.0, 1.0], strength: typing.SupportsFloat | typing.SupportsIndex = 1.0) -> typing.Annotated[list[float], "FixedSize(3)"]:
    """
    Joint torque in the parent frame (joint convention).
    """
def _reduced_dynamics(character_path: str, states: collections.abc.Sequence[typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(13)"]]) -> dict:
    """
    The reduced model's M, C and body Jacobians at these body states (core/reduced_model.h).
    """
def _shares_compiled_style(world: locotest._core.World, a: typing.SupportsInt | typing.SupportsIndex, b: typing.SupportsInt | typing.SupportsIndex) -> bool:
    """
    Whether the controllers of characters a and b of a locotest._core.World share one compiled style.
    """
def _traced_steps(world: locotest._core.World, character: typing.SupportsInt | typing.SupportsIndex, n: typing.SupportsInt | typing.SupportsIndex) -> list:
    """
    Steps a locotest._core.World n times with a trace on character c's controller; per step, what it traced
    of the swing-foot target and the terrain terms (unplanned_height, unplanned_probe, ...).
    """
def _two_link_ik(hip: typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(3)"], target: typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(3)"], normal: typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(3)"], thigh: typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(3)"], shin: typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(3)"], knee_axis: typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(3)"]) -> tuple[typing.Annotated[list[float], "FixedSize(4)"], typing.Annotated[list[float], "FixedSize(4)"], typing.Annotated[list[float], "FixedSize(3)"]]:
    """
    (q_hip wxyz, q_knee wxyz, knee position).
    """
def evaluate_controller_instant(character_path: str, controller_path: str, golden_json: str) -> str:
    """
    Replays one recorded instant of the original controller (golden JSON text) and returns every
    intermediate quantity as JSON text in the golden file's layout (targets, ik, pd, torque_stages, ...).
    """
