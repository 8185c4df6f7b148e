"""
locotest's C++ core: characters, engines, the walking controller and the stepping loop.
"""
from __future__ import annotations
import collections.abc
import numpy
import numpy.typing
import typing
__all__: list[str] = ['SimulationDivergedError', 'WalkController', 'World', 'WorldBusyError', 'build_info', 'character_model', 'character_summary', 'engine_info', 'engine_options', 'engines', 'engines_not_built', 'load_engine_plugin', 'register_python_engine', 'step_worlds', 'terrain_height', 'unregister_engine']
class SimulationDivergedError(RuntimeError):
    pass
class WorldBusyError(RuntimeError):
    pass
class WalkController:
    """
    The walking controller of one character: style parameters and FSM state.
    """
    def _set_terrain_adaptation(self, swing_from_ground: bool, lean_per_slope: typing.SupportsFloat | typing.SupportsIndex, slope_force: typing.SupportsFloat | typing.SupportsIndex, toe_margin: typing.SupportsFloat | typing.SupportsIndex = 0.1, slope_base: typing.SupportsFloat | typing.SupportsIndex = 0.1) -> None:
        ...
    def set_duck_foot(self, angle: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    def set_knee_bend(self, angle: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    def set_upper_body_pose(self, lean_sagittal: typing.SupportsFloat | typing.SupportsIndex, lean_coronal: typing.SupportsFloat | typing.SupportsIndex, twist: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def _terrain_adaptation(self) -> dict:
        ...
    @property
    def cycle(self) -> int:
        """
        Completed steps (stance changes).
        """
    @property
    def cycle_duration(self) -> float:
        """
        Duration of one step (the study's cycle), s; applied at the next stance change.
        """
    @cycle_duration.setter
    def cycle_duration(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def desired_heading(self) -> float:
        ...
    @property
    def heading(self) -> float:
        """
        Requested heading, rad about +y (a turn starts now if < 1 rad away, else at the next step).
        """
    @heading.setter
    def heading(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def heading_now(self) -> float:
        """
        Current heading of the pelvis, rad.
        """
    @property
    def phase(self) -> float:
        """
        Phase of the current step in [0, 1).
        """
    @property
    def sideways_speed(self) -> float:
        """
        Desired sideways speed, m/s (+ = the character's left).
        """
    @sideways_speed.setter
    def sideways_speed(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def speed(self) -> float:
        """
        Desired forward speed, m/s.
        """
    @speed.setter
    def speed(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def stance(self) -> str:
        """
        The stance foot: 'left' or 'right'.
        """
    @property
    def state_duration(self) -> float:
        """
        Duration of the current step, s (what the FSM runs on).
        """
    @property
    def step_height(self) -> float:
        """
        Extra swing-foot height at mid-step, m.
        """
    @step_height.setter
    def step_height(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def step_width(self) -> float:
        """
        Step width, m.
        """
    @step_width.setter
    def step_width(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def style(self) -> str:
        ...
    @property
    def turning(self) -> bool:
        ...
class World:
    """
    One physics engine with its characters (the C++ core; see locotest.World).
    """
    def __init__(self, engine: str, dt: typing.SupportsFloat | typing.SupportsIndex, options: dict = {}, threads: typing.SupportsInt | typing.SupportsIndex = 0, shared: bool = False) -> None:
        ...
    def add_character(self, path: str, position: collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex] | None = None, heading: typing.SupportsFloat | typing.SupportsIndex = 0.0, use_start_state: bool = True, offset: collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex] | None = None) -> int:
        ...
    def body_angular_velocities(self, character: typing.SupportsInt | typing.SupportsIndex) -> numpy.typing.NDArray[numpy.float64]:
        ...
    def body_inertias(self, character: typing.SupportsInt | typing.SupportsIndex) -> numpy.typing.NDArray[numpy.float64]:
        ...
    def body_linear_velocities(self, character: typing.SupportsInt | typing.SupportsIndex) -> numpy.typing.NDArray[numpy.float64]:
        ...
    def body_masses(self, character: typing.SupportsInt | typing.SupportsIndex) -> numpy.typing.NDArray[numpy.float64]:
        ...
    def body_names(self, character: typing.SupportsInt | typing.SupportsIndex) -> list[str]:
        ...
    def body_orientations(self, character: typing.SupportsInt | typing.SupportsIndex) -> numpy.typing.NDArray[numpy.float64]:
        ...
    def body_positions(self, character: typing.SupportsInt | typing.SupportsIndex) -> numpy.typing.NDArray[numpy.float64]:
        ...
    def body_states(self, character: typing.SupportsInt | typing.SupportsIndex) -> numpy.typing.NDArray[numpy.float64]:
        ...
    def capture_torques(self, character: typing.SupportsInt | typing.SupportsIndex, steps: typing.SupportsInt | typing.SupportsIndex) -> None:
        """
        Records the joint torques applied in each of the next `steps` steps.
        """
    def captured_torques(self, character: typing.SupportsInt | typing.SupportsIndex) -> numpy.typing.NDArray[numpy.float64]:
        """
        (steps, joints, 3) the torques captured so far.
        """
    def character_height(self, character: typing.SupportsInt | typing.SupportsIndex) -> float:
        ...
    def character_model(self, character: typing.SupportsInt | typing.SupportsIndex) -> dict:
        """
        The character's model as loaded, as the dict locotest._core.character_model gives.
        """
    def character_name(self, character: typing.SupportsInt | typing.SupportsIndex) -> str:
        ...
    def character_shapes(self, character: typing.SupportsInt | typing.SupportsIndex) -> list:
        """
        Per body, its collision shapes in the body frame (dicts).
        """
    def contacts(self, character: typing.SupportsInt | typing.SupportsIndex) -> dict:
        ...
    def controller(self, character: typing.SupportsInt | typing.SupportsIndex) -> WalkController | None:
        """
        The character's WalkController, or None. The handle follows this controller only: after set_controller it raises (take a new one).
        """
    def degrees_of_freedom(self, character: typing.SupportsInt | typing.SupportsIndex) -> int:
        """
        Degrees of freedom of the character as the engine built it (-1 if the engine cannot tell).
        """
    def engine_mass_properties(self, character: typing.SupportsInt | typing.SupportsIndex) -> typing.Any:
        """
        (masses (n,), principal inertias (n, 3)) as the engine holds them, or None.
        """
    def fall_time(self, character: typing.SupportsInt | typing.SupportsIndex) -> float:
        ...
    def fallen(self, character: typing.SupportsInt | typing.SupportsIndex) -> bool:
        ...
    def fix_root(self, character: typing.SupportsInt | typing.SupportsIndex, fixed: bool = True) -> None:
        ...
    def foot_bodies(self, character: typing.SupportsInt | typing.SupportsIndex) -> list[int]:
        """
        Indices of the bodies that are feet (lFoot, rFoot and the bodies below them, the toes), ascending: the bodies whose contacts count as ground reaction forces and whose ground contact is not a fall.
        """
    def hold_pose(self, character: typing.SupportsInt | typing.SupportsIndex, frequency: typing.SupportsFloat | typing.SupportsIndex = 30.0, damping_ratio: typing.SupportsFloat | typing.SupportsIndex = 1.0, pd: str = 'explicit', targets: typing.Annotated[numpy.typing.ArrayLike, numpy.float64] | None = None) -> None:
        """
        Holds every joint at the identity pose (or at targets, (n_joints, 4) child-in-parent rotations w, x, y, z) with a PD sized to the inertia it carries (kp = I w^2, kd = 2 zeta I w). pd="explicit" adds that torque each step (kd capped at 0.25 I_body / dt, the explicit PD's stability bound); pd="engine" hands the same targets and gains to the engine's own implicit joint drive each step (docs/engines.md), kd uncapped; ValueError for another pd or an engine without a drive.
        """
    def joint_angles(self, character: typing.SupportsInt | typing.SupportsIndex) -> numpy.typing.NDArray[numpy.float64]:
        ...
    def joint_limits(self, character: typing.SupportsInt | typing.SupportsIndex) -> numpy.typing.NDArray[numpy.float64]:
        ...
    def joint_names(self, character: typing.SupportsInt | typing.SupportsIndex) -> list[str]:
        ...
    def joint_parents_children(self, character: typing.SupportsInt | typing.SupportsIndex) -> list[tuple[int, int]]:
        ...
    def joint_torques(self, character: typing.SupportsInt | typing.SupportsIndex) -> numpy.typing.NDArray[numpy.float64]:
        ...
    def joint_types(self, character: typing.SupportsInt | typing.SupportsIndex) -> list[str]:
        ...
    def lowest_points(self, character: typing.SupportsInt | typing.SupportsIndex) -> numpy.typing.NDArray[numpy.float64]:
        """
        (n_bodies,) lowest height (m) of each body's collision shapes.
        """
    def pd_mode(self, character: typing.SupportsInt | typing.SupportsIndex) -> str:
        ...
    def push(self, character: typing.SupportsInt | typing.SupportsIndex, body: typing.SupportsInt | typing.SupportsIndex, force: collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], torque: collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], duration: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    def pushes(self) -> list:
        """
        The pushes since the start or the last reset: dicts of character, body (name), force, torque, start, duration.
        """
    def record(self, character: typing.SupportsInt | typing.SupportsIndex, hz: typing.SupportsFloat | typing.SupportsIndex) -> int:
        ...
    def recording_arrays(self, recording: typing.SupportsInt | typing.SupportsIndex) -> dict:
        """
        Every buffer of a recording, as arrays of the frames so far. While another thread steps the world these are the frames complete at the moment of the call (a consistent snapshot).
        """
    def recording_frames(self, recording: typing.SupportsInt | typing.SupportsIndex) -> int:
        """
        Frames recorded so far (also while another thread steps the world).
        """
    def recording_pushes(self, recording: typing.SupportsInt | typing.SupportsIndex) -> list:
        """
        The pushes on the recorded character while it was recorded, those under way at its start included (also while another thread steps the world).
        """
    def release_pose(self, character: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def replay_torques(self, character: typing.SupportsInt | typing.SupportsIndex, torques: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        """
        Applies these (steps, joints, 3) torques, one row per step, instead of the character's own.
        """
    def reset(self) -> None:
        """
        Back to time 0 with the same characters, start poses and controllers (World::reset).
        """
    def run(self, seconds: typing.SupportsFloat | typing.SupportsIndex, stop_on_fall: bool = False) -> int:
        ...
    def set_controller(self, character: typing.SupportsInt | typing.SupportsIndex, path: str) -> None:
        ...
    def set_controller_text(self, character: typing.SupportsInt | typing.SupportsIndex, text: str, source: str) -> None:
        """
        Gives the character a controller parsed from JSON text; `source` names it in error messages.
        """
    def set_joint_torques(self, character: typing.SupportsInt | typing.SupportsIndex, torques: typing.Annotated[numpy.typing.ArrayLike, numpy.float64] | None) -> None:
        ...
    def set_pd_mode(self, character: typing.SupportsInt | typing.SupportsIndex, mode: str) -> None:
        """
        The PD mode of the character's controller: 'explicit', 'stable' or 'engine' (docs/controller.md#pd-modes).
        """
    def set_state(self, character: typing.SupportsInt | typing.SupportsIndex, states: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    def set_terrain(self, ground_height: typing.SupportsFloat | typing.SupportsIndex, boxes: collections.abc.Sequence[collections.abc.Sequence[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex]]], planes: collections.abc.Sequence[collections.abc.Sequence[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex]]]) -> None:
        """
        Static terrain for every engine world of this World, before the first character: boxes as [centre (3), quaternion w, x, y, z, size (3) full lengths], half-spaces as [normal (3), point (3)], m.
        """
    def state_hash(self) -> int:
        ...
    def step(self, n: typing.SupportsInt | typing.SupportsIndex = 1) -> None:
        """
        Advance n fixed steps of dt seconds (in C++, without the GIL).
        """
    def stop_recording(self, recording: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def terrain_height(self, x: typing.SupportsFloat | typing.SupportsIndex, z: typing.SupportsFloat | typing.SupportsIndex) -> float:
        """
        The top of the terrain (the ground included) at (x, z), m.
        """
    @property
    def dt(self) -> float:
        ...
    @property
    def engine(self) -> str:
        ...
    @property
    def engine_info(self) -> dict:
        ...
    @property
    def fall_height(self) -> float:
        """
        A root CM below this height (m) above the terrain under it counts as a fall.
        """
    @fall_height.setter
    def fall_height(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def joint_drive(self) -> str:
        """
        What the engine's own implicit joint drive is (hold_pose(pd="engine")), "" when it has none (docs/engines.md).
        """
    @property
    def max_speed(self) -> float:
        """
        A body faster than this (m/s) counts as a blow-up: a finite speed in (0, 1e12].
        """
    @max_speed.setter
    def max_speed(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def n_characters(self) -> int:
        ...
    @property
    def options(self) -> dict:
        ...
    @property
    def shared(self) -> bool:
        """
        Whether all characters share one engine world.
        """
    @property
    def steps_taken(self) -> int:
        ...
    @property
    def threads(self) -> int:
        """
        Threads that step independent characters.
        """
    @property
    def time(self) -> float:
        ...
def build_info() -> dict:
    """
    Version, source hash, compile flags, and each engine's library and version, as a dict.
    """
def character_model(path: str) -> dict:
    """
    A character file as the dict a Python engine's add_character receives.
    """
def character_summary(path: str) -> dict:
    """
    Loads and validates a character file; returns its names and masses. Raises ValueError naming the file and field on a bad file.
    """
def engine_info(engine: str) -> dict:
    """
    What the registry knows of an engine: library (with version), solver, origin ('built in', 'plugin <path>', 'python'), concurrent, profile_entry_points and run-time details.
    """
def engine_options(engine: str) -> list:
    """
    The options an engine declares: a list of dicts with name, type ('number', 'integer', 'flag', 'word'), default, min, max (None when unbounded), min_open, max_open, choices, accepts (in words) and doc.
    """
def engines() -> list[str]:
    """
    Engine names this process can create (built in and registered), e.g. ['ode', 'ode-quick'].
    """
def engines_not_built() -> list[str]:
    """
    Engines this source knows but this build left out, with why.
    """
def load_engine_plugin(path: str) -> list[str]:
    """
    Loads a C++ engine plugin (a shared library) and registers its engines; returns their names.
    """
def register_python_engine(name: str, factory: typing.Any, options: collections.abc.Sequence[dict], library: str, solver: str, replace: bool) -> None:
    """
    Registers an engine written in Python (see locotest.register_engine).
    """
def step_worlds(worlds: collections.abc.Sequence[World], n: typing.SupportsInt | typing.SupportsIndex, threads: typing.SupportsInt | typing.SupportsIndex = 0) -> None:
    """
    Steps independent worlds n steps each on up to `threads` threads (0 = every core), without the GIL; each World at most once, Ctrl-C honoured every 2000 steps.
    """
def terrain_height(ground_height: typing.SupportsFloat | typing.SupportsIndex, boxes: collections.abc.Sequence[collections.abc.Sequence[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex]]], planes: collections.abc.Sequence[collections.abc.Sequence[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex]]], x: typing.SupportsFloat | typing.SupportsIndex, z: typing.SupportsFloat | typing.SupportsIndex) -> float:
    """
    The top of this terrain (World.set_terrain's arguments) at (x, z), m.
    """
def unregister_engine(name: str) -> bool:
    """
    Removes an engine registered at run time; returns whether one was removed.
    """
