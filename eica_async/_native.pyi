"""Type stubs of the native core (Rust, native/src/py.rs)."""

from collections.abc import Callable, Iterable, Sequence
from typing import Any, Protocol, Self

import numpy as np
import numpy.typing as npt

def crc16(data: bytes | bytearray | memoryview, init: int | None = None, /) -> int:
    """CRC-16 of Dynamixel Protocol 2.0 (CRC-16/UMTS) of ``data``; continued from ``init``
    when given, so that ``crc16(b, crc16(a)) == crc16(a + b)``."""

# -- the servo bus (native/src/py_bus.rs) ---------------------------------------------------

TABLE_SIZE: int  # bytes of a simulated control table (the last register ends at 661)

class PacketError(ValueError):
    """Bytes that are not a valid Protocol 2.0 packet; ``args``: (kind, message, servo_id),
    kind one of ``"crc"``, ``"framing"``, ``"invalid"``."""

def encode_packet(servo_id: int, instruction: int, params: bytes | bytearray, /) -> bytes:
    """An instruction packet (stuffed, with its CRC); PacketError('invalid', ...) for an ID
    outside 0..254 or a packet longer than 1024 bytes."""

def encode_status_packet(servo_id: int, error: int, params: bytes | bytearray, /) -> bytes:
    """A status packet from ``servo_id`` with ERROR byte ``error``."""

def decode_packet(packet: bytes | bytearray, /) -> tuple[int, int, bytes, int]:
    """One whole packet: (servo_id, instruction, params, error); PacketError otherwise."""

def stuff(region: bytes | bytearray, /) -> bytes:
    """Byte stuffing of an INST+PARAM region (every FF FF FD followed by FD)."""

def unstuff(region: bytes | bytearray, /) -> bytes:
    """The inverse of ``stuff``; PacketError('framing', ...) for a lone FF FF FD."""

def sort_status_block(rx: bytes | bytearray, ids: bytes | bytearray, length: int, /) -> tuple[
        bytes, bytes, bytes]:
    """A sync read's window sorted out per servo of ``ids`` (``length`` data bytes each):
    (outcomes, details, data). Outcome per servo: 0 ok (detail: its ERROR byte), 1 no
    response, 2 CRC error, 3 framing error, 4 status error (detail: the number), 5 wrong
    data length (detail: how many); data: ``len(ids) * length`` bytes, zeros where none."""

class PacketParser:
    """The resynchronising stream parser: packets as (servo_id, instruction, params, error),
    errors as (kind, message, servo_id), in stream order."""

    def __init__(self) -> None: ...
    def feed(self, data: bytes | bytearray, /) -> list[
        tuple[int, int, bytes, int] | tuple[str, str, int | None]]: ...
    def flush(self) -> list[tuple[int, int, bytes, int] | tuple[str, str, int | None]]: ...
    @property
    def pending(self) -> int: ...
    def counts(self) -> tuple[int, int, int]:
        """(garbage bytes, CRC errors, framing errors) since the start."""

class ServoBus:
    """Simulated X-series servos on one bus. ``specs``: per servo (id, model number, lag
    time constant s, Velocity Limit register, min raw, max raw, initial raw counts, Return
    Delay Time register); ``cycle_s``: the bus step, s."""

    def __init__(self, specs: list[tuple[int, int, float, int, int, int, int, int]],
                 cycle_s: float, /) -> None: ...
    def __len__(self) -> int: ...
    def ids(self) -> list[int]: ...
    @property
    def next_step_t(self) -> float:
        """When the next bus step is due, s."""
    def counts(self) -> tuple[int, int, int]:
        """(bus steps run, packets received, of them bad) since the start."""
    @property
    def any_hw_error(self) -> bool: ...
    def advance_to(self, t: float, /) -> None:
        """Run every bus step due at or before ``t`` (s)."""
    def step_by(self, dt: float, n: int = 1) -> None:
        """``n`` steps of ``dt`` s outside the bus clock (the Realtime Tick is left alone)."""
    @property
    def cycle_s(self) -> float: ...
    @cycle_s.setter
    def cycle_s(self, value: float) -> None: ...
    def step_once(self) -> float:
        """One bus step; its time (s)."""
    def receive(self, data: bytes | bytearray, t: float, t_first: float | None = None,
                merge: bool = True) -> list[tuple[float, bytes, int, int]]:
        """Bytes that reached the servos from ``t_first`` to ``t`` (s): the status packets,
        (start s, bytes, servo id, packets), equal-sized answers merged when ``merge``."""
    def peek(self, i: int, address: int, length: int, /) -> bytes:
        """Raw table bytes of servo ``i`` (no access checks)."""
    def poke(self, i: int, address: int, data: bytes | bytearray, /) -> None:
        """Raw write into servo ``i``'s table, bypassing every check (tests, fault set-up)."""
    def read(self, i: int, address: int, length: int, /) -> tuple[int, bytes]:
        """A read as the firmware does it: (0, bytes) or (status error number, b"")."""
    def write(self, i: int, address: int, data: bytes | bytearray, /) -> int:
        """A write as the firmware does it: 0, or the status error number (nothing written)."""
    def raise_hw_error(self, i: int, bits: int, /) -> None: ...
    def hw_error(self, i: int, /) -> int: ...
    def reboot(self, i: int, /) -> None: ...
    def motor_positions(self) -> list[float]:
        """The motors' exact positions (counts, float)."""
    hooked: bool
    """True: a ``SimLink`` hands this bus's packets to the Python bus object's ``receive``
    (fault injection, a tap) instead of to the native servos."""

# -- the bus master and the simulated link (native/src/py_master.rs) ----------------------

class SimLink:
    """The simulated half-duplex link over a ``ServoBus`` (``bus``: one, or an object whose
    ``core`` is one and whose ``receive(data, t, t_first)`` -> [(start s, bytes, servo id,
    late, packets)] is called while ``core.hooked``). ``baud`` > 0; a packet takes
    ``bytes * 10 / baud`` s. Extra arguments are left to a subclass's ``__init__``."""

    def __init__(self, bus: object, baud: int, *args: object, **kwargs: object) -> None: ...
    def set_impair(self, impair: Callable[[bytes, float, str], bytes | None] | None, /) -> None:
        """The fault injector: ``impair(data, t s, "to_bus" | "to_host")`` -> the bytes
        delivered, or None (dropped); None removes it."""
    @property
    def baud(self) -> int: ...
    @property
    def free_at(self) -> float:
        """When the wire is next free, s."""
    def stats_tuple(self) -> tuple[int, int, int, int, int, int, int, float]:
        """(bytes_to_bus, bytes_to_host, packets_to_bus, packets_to_host, dropped, corrupted,
        flushed_bytes, busy_s)."""
    def transfer_time(self, nbytes: int, /) -> float:
        """Seconds ``nbytes`` bytes take on the wire."""
    def send(self, data: bytes | bytearray, t: float, /) -> float:
        """Transmit from ``t`` (s, or when the wire is free); when the last byte left, s."""
    def read_until(self, deadline: float, /) -> tuple[bytes, float]:
        """(bytes arrived by ``deadline`` s, when the last arrived s; -1.0: none)."""
    def clear_rx(self) -> int:
        """Drop what is waiting; how many bytes."""

class CycleReport:
    """One bus cycle's outcome. Arrays (n,), last known values, a new copy on each access."""

    @property
    def t_start(self) -> float: ...
    @property
    def t_end(self) -> float: ...
    @property
    def overrun(self) -> bool:
        """The cycle's traffic took longer than one bus cycle."""
    @property
    def fresh(self) -> npt.NDArray[np.bool_]:
        """(n,) read this cycle."""
    @property
    def goal_raw(self) -> npt.NDArray[np.int32]:
        """(n,) Goal Position, counts."""
    @property
    def present_raw(self) -> npt.NDArray[np.int32]:
        """(n,) Present Position, counts."""
    @property
    def velocity_raw(self) -> npt.NDArray[np.int32]:
        """(n,) Present Velocity, 0.229 rpm units."""
    @property
    def events(self) -> tuple[Any, ...]:
        """The faults detected since the previous report (``make_event``'s records)."""

class ServoState:
    """One executer cycle's measured state (``hal.ServoState``); built positionally."""

    def __new__(cls, t: float, names: tuple[str, ...], positions: npt.NDArray[np.float64],
                velocities: npt.NDArray[np.float64], fresh: npt.NDArray[np.bool_],
                hardware_error: npt.NDArray[np.int64], torque_on: bool,
                events: tuple[Any, ...]) -> Self: ...
    @property
    def t(self) -> float:
        """When the state read ended, s."""
    @property
    def names(self) -> tuple[str, ...]:
        """The joints, in servo order."""
    @property
    def positions(self) -> npt.NDArray[np.float64]:
        """(n,) rad, last known."""
    @property
    def velocities(self) -> npt.NDArray[np.float64]:
        """(n,) rad/s, last known."""
    @property
    def fresh(self) -> npt.NDArray[np.bool_]:
        """(n,) read this cycle."""
    @property
    def hardware_error(self) -> npt.NDArray[np.int64]:
        """(n,) latched Hardware Error Status (0: none), read-only."""
    @property
    def torque_on(self) -> bool: ...
    @property
    def events(self) -> tuple[Any, ...]:
        """Faults detected this cycle (``master.LineEvent``)."""

class BusMaster:
    """The bus master for servos ``ids`` on ``link`` (a ``SimLink``: all native; else any
    object with send/read_until/clear_rx/transfer_time). ``make_event(t s, servo id, kind,
    detail)`` builds a detected fault's record (kind: ``master.Detected`` value). Times s."""

    def __new__(cls, link: object, ids: list[int], cycle_s: float,
                timeout_margin_s: float = 0.0005, return_delay_s: float = 0.0,
                make_event: Callable[[float, int, str, str], Any] | None = None) -> Self: ...
    @property
    def link(self) -> Any: ...
    @property
    def ids(self) -> tuple[int, ...]: ...
    @property
    def cycle_s(self) -> float: ...
    t: float
    """When the last transaction ended, s."""
    @property
    def blocked(self) -> npt.NDArray[np.bool_]:
        """(n,) goal writes blocked (a hardware error until a reboot), a copy."""
    def cycle(self, now: float, goals_raw: npt.ArrayLike | None = None,
              mask: npt.ArrayLike | None = None) -> CycleReport:
        """Sync write ``goals_raw`` (n,) counts, cast into int32 as numpy casts, where ``mask``
        (n,) bool and not blocked; then sync read the state; from ``now`` s. One call."""
    def write_goals(self, goals_raw: npt.ArrayLike, mask: npt.ArrayLike | None,
                    now: float, /) -> None:
        """The sync write of ``cycle`` alone."""
    def read_state(self, now: float, t_start: float | None = None) -> CycleReport:
        """The sync read of ``cycle`` alone (``t_start``: the report's, default ``now``)."""
    def ping(self, sid: int, now: float, /) -> int | None:
        """Model number of servo ``sid``, or None (no answer)."""
    def read(self, sid: int, address: int, length: int, now: float, /) -> bytes | None: ...
    def write(self, sid: int, address: int, data: bytes | bytearray, now: float, /) -> bool: ...
    def reboot(self, sid: int, now: float, /) -> bool:
        """On success the servo's hardware error is cleared and its writes unblocked."""
    def sync_write(self, address: int, length: int, items: Sequence[tuple[int, bytes]],
                   now: float, /) -> None: ...
    def sync_read(self, address: int, length: int, ids: Sequence[int], now: float, /
                  ) -> dict[int, bytes]:
        """Data of each servo that answered validly (the others become events)."""
    def set_joints(self, names: tuple[str, ...], zero_raw: Sequence[int],
                   direction: Sequence[int], raw_lo: Sequence[int], raw_hi: Sequence[int],
                   rad_per_count: float, rad_s_per_unit: float, /) -> None:
        """The servos' joints, same order: names, zero offset (counts), direction (1 or -1),
        raw position limits (counts); rad per position count, rad/s per velocity unit.
        Needed by the joint-unit methods below (a ``ValueError`` before); torque counts as
        off until switched."""
    def to_raw(self, q: Sequence[float], /) -> tuple[npt.NDArray[np.int32],
                                                    npt.NDArray[np.bool_]]:
        """((n,) goals in counts, rounded half to even and clamped into each joint's raw
        limits; (n,) finite) for angles ``q`` (n,) rad; a non-finite angle's count is 0."""
    def write_positions(self, q: Sequence[float], mask: npt.ArrayLike | None, now: float, /
                        ) -> None:
        """Sync write the goals of angles ``q`` (n,) rad where ``mask`` (n,) bool, finite
        and not blocked, from ``now`` s; non-finite angles are counted (``refused_goals``)."""
    def torque_all(self, on: bool, now: float, /) -> None:
        """Torque on (each servo not blocked) or off (all), one sync write, from ``now`` s."""
    def apply(self, now: float, targets: Any, /) -> None:
        """The governor's output ``targets`` (``safety.Targets``: ``q`` (n,) rad,
        ``write_mask`` (n,) bool or None, ``torque_on``) from ``now`` s: ``torque_on`` False
        switches torque off (once), nothing written; else ``write_positions(q,
        write_mask)``, then torque on if it was off."""
    def read_joints(self, now: float, /) -> ServoState:
        """Sync read every servo from ``now`` s: the state in joint units."""
    def step(self, now: float, targets: Any, /) -> ServoState:
        """The executer backend's step in one call: ``apply`` then ``read_joints``."""
    @property
    def torque_on(self) -> bool:
        """As last switched (``torque_all``, ``apply``, ``step``)."""
    @property
    def cycles(self) -> int:
        """State reads in joint units (``read_joints``, ``step``)."""
    @property
    def overruns(self) -> int:
        """Of ``cycles``, those whose traffic took longer than one bus cycle."""
    @property
    def refused_goals(self) -> int:
        """Goal angles refused because they were not finite."""
    def hardware_errors(self) -> npt.NDArray[np.int64]:
        """(n,) latched Hardware Error Status (-1: alert seen, bits unreadable); read-only,
        the same array until it changes."""
    def health_rows(self) -> list[tuple[int, bool, int, int | None, bool, int,
                                        dict[str, int], Any]]:
        """Per servo (id, responding, hardware error, temperature °C or None, writes blocked,
        ok reads, fault counts by kind, last event or None)."""

    # the servo line on its own thread in real time (decision 0148)
    def start_line(self, t0: float, watchdog_s: float, period_s: float | None = None) -> None:
        """A cycle every ``period_s`` (default ``cycle_s``) s from now at line time ``t0`` +
        k ``period_s``, writing the targets posted since the previous cycle once (unless
        older than ``watchdog_s``) and reading the state; only over a native ``SimLink``
        with no Python hooks."""
    def stop_line(self) -> None:
        """Stop the thread and wait for it; ``LineStopped`` if it had ended with an error."""
    @property
    def line_running(self) -> bool: ...
    def line_stats(self) -> tuple[int, int, int, int]:
        """(cycles run, deadlines skipped, posts dropped as stale, fault events dropped)."""
    def post(self, now: float, targets: object) -> None:
        """The governor's targets (as ``apply`` takes them), written at the line's next
        cycle (a later post before it takes their place)."""
    def latest(self) -> ServoState | None:
        """The last state read and the faults since the previous call; None: no new cycle."""


class LineStopped(RuntimeError):
    """The servo line's thread has ended; args: (why,)."""


# -- the Robovie II head kinematics (native/src/py_kinematics.rs) -------------------------

class HeadKinematics:
    """Forward and inverse head kinematics: ``neck_base`` (world, m), ``eye_offset`` (head
    frame, m), ``lo``/``hi`` [yaw, pitch, roll] limits (rad). Array arguments are any
    array-like (..., 3), cast to float64; another last axis is a ``ValueError``."""

    def __new__(cls, neck_base: Sequence[float], eye_offset: Sequence[float],
                lo: Sequence[float], hi: Sequence[float]) -> Self: ...
    @property
    def lo(self) -> npt.NDArray[np.float64]:
        """(3,) lower limits, rad."""
    @property
    def hi(self) -> npt.NDArray[np.float64]:
        """(3,) upper limits, rad."""
    def rotation(self, neck: npt.ArrayLike, /) -> npt.NDArray[np.float64]:
        """(..., 3, 3) head rotations from (..., 3) [yaw, pitch, roll] rad."""
    def pose(self, neck: npt.ArrayLike, /) -> tuple[npt.NDArray[np.float64],
                                                   npt.NDArray[np.float64]]:
        """(head position (..., 3) m, rotation (..., 3, 3)), world frame."""
    def line_of_sight(self, neck: npt.ArrayLike, /) -> npt.NDArray[np.float64]:
        """(..., 3) unit forward vectors, world frame."""
    def pose_of(self, yaw: float, pitch: float, roll: float, /) -> tuple[
            tuple[float, float, float], tuple[float, float, float]]:
        """One pose: (head position m, line of sight), plain floats."""
    def neck_angles_for_point(self, x: float, y: float, z: float, /
                              ) -> tuple[float, float, float]:
        """(yaw, pitch, roll) rad looking at world point (x, y, z) m, clamped, roll 0."""
    def neck_angles_for_target(self, point: npt.ArrayLike, /) -> npt.NDArray[np.float64]:
        """(..., 3) neck angles rad looking at world points (..., 3) m, clamped, roll 0."""

# --- the gaze controller (native/src/py_gaze.rs) ---

_F64 = npt.NDArray[np.float64]

def polar_rotation(cross: _F64, /) -> _F64:
    """The proper rotation (3, 3) R minimising sum |R p_i - q_i|^2 for the cross-covariance
    ``cross`` (3, 3) = sum p_i q_i^T (Kabsch); all NaN when ``cross`` is not finite."""

_Vec3 = tuple[float, float, float]

class HeadStream:
    """Human-Head's marker path (native/src/humanhead.rs): the head's layout (N, 3) float64,
    m in the head frame, and its Kabsch fit with the leave-one-out refit of an outlier (a
    fit whose RMS residual exceeds ``max_rms`` m gives no pose); the pose held through
    frames that give none, and stale once older than ``stale_after_s`` s; the fit
    residual's running average (time constant ``noise_window_s`` s) and the low-pass of the
    position and line of sight (time constant ``smoothing_s`` s, growing with the residual
    over ``noise_ref_m`` m up to ``max_smoothing_s`` s; in two stages through the
    cross-covariance when ``smooth_cross``)."""

    def __init__(self, layout: _F64, *, min_markers: int, min_spread: float,
                 reject_outlier: bool, outlier_threshold: float, max_rms: float,
                 stale_after_s: float, smoothing_s: float, noise_ref_m: float,
                 max_smoothing_s: float, noise_window_s: float, smooth_cross: bool) -> None: ...
    @property
    def markers(self) -> int:
        """How many markers the layout has (N)."""
    def fit(self, observed: _F64, valid: npt.NDArray[np.bool_] | None = None, now: float = 0.0
            ) -> tuple[tuple[_F64, _F64, _F64] | None, float, int, int]:
        """Fit one frame ``observed`` (N, 3) float64, m, with ``valid`` (N,) bool, at ``now``
        s (markers with a non-finite coordinate count as missing); a pose replaces the held
        one. Returns ``(pose, rms, n_used, rejected)``: pose ``(position (3,), rotation (3,
        3), cross-covariance (3, 3))`` or None, rms the RMS residual in m (NaN without a
        pose), rejected the dropped outlier's index or -1. ``ValueError`` for another shape."""
    def step(self, frames: Iterable[_Frame], now: float
             ) -> tuple[float, tuple[_Vec3, _Vec3] | None] | None:
        """One step at ``now`` s on the marker frames since the last: per frame the markers'
        ``positions`` (M, 3) float32/float64, m, the head's N markers first, and their
        ``valid`` (M,) bool. Fits the frames' mean. None before any pose; ``(measured,
        None)`` when the held pose (fitted at ``measured`` s) is stale; else ``(measured,
        (position m, unit line of sight))`` low-passed. ``ValueError`` naming the frame for
        a bad shape, ``TypeError`` for arrays of another kind."""
    def smooth(self, position: _Vec3, direction: _Vec3, now: float) -> tuple[_Vec3, _Vec3]:
        """The low-pass of a pose from elsewhere (a head-pose tracker): m, unit vector."""
    def restart(self) -> None:
        """Start the low-pass afresh with the next pose."""
    @property
    def noise_ratio(self) -> float:
        """The averaged fit residual over ``noise_ref_m`` when above it, else 1.0."""
    @property
    def residual_m(self) -> float:
        """m: the averaged fit residual, 0.0 before the first fit."""
    @property
    def held_time(self) -> float | None:
        """s: when the held pose was fitted, None before any."""
    def counts(self) -> tuple[int, int, int, int]:
        """(frames, fitted, no pose, outliers dropped)."""

_Component = tuple[int, float, _Vec3, float, float, float]

class GazeMap:
    """Algorithm 4's state and step (native/src/gazemap.rs); parameters as
    ``actors.gaze.gazemap.GazeMapParams`` (m, per step), checked there."""

    def __init__(self, *, epsilon: float, nu: int, w0: float, sigma0: float, delta0: float,
                 eta_w: float, d0: float, eta_sigma: float, sigma_max: float, eta_mu: float,
                 beta: float, beta_r: float, recency_step: float, max_components: int,
                 min_weight: float) -> None: ...
    def __len__(self) -> int: ...
    def step(self, focus: _Vec3 | None, now: float) -> int:
        """One step with a finite focus (m) or None at ``now`` s: 0 none, 1 gathering,
        2 created, 3 updated. ``ValueError`` for a focus that is not finite."""
    @property
    def last_component(self) -> int | None: ...
    @property
    def spread_scale(self) -> float: ...
    @spread_scale.setter
    def spread_scale(self, value: float) -> None: ...
    def components(self) -> tuple[npt.NDArray[np.int64], _F64, _F64, _F64, _F64, _F64]:
        """(ids (K,), w (K,), mu (K, 3) m, sigma (K,) m, w_r (K,), t (K,) s), copies."""
    def strongest(self) -> _Component | None:
        """(id, w, mu m, sigma m, w_r, t s) of the greatest w; None when empty."""
    def most_recent(self) -> _Component | None:
        """The same for the greatest w_r."""
    def max_weight(self) -> float: ...
    def total_weight(self) -> float: ...
    def density(self, points: _F64, /) -> _F64:
        """rho (Q,), 1/m^3, at points (Q, 3) m."""

def gaze_focus(position: _Vec3, direction: _Vec3, targets: list[_Vec3],
               angular_tolerance: float, fallback_distance: float, min_depth: float, /
               ) -> tuple[_Vec3, int, float]:
    """The gaze focus of a head at ``position`` m looking along ``direction`` among the
    scene points ``targets`` m (tolerance rad, distances m): (point m, target index or -1,
    angle rad or NaN)."""

class GazeInference:
    """Gaze-Map's line-of-sight estimate (native/src/attention.rs): the inverse eye-head
    model of ``actors.gaze.attention`` (its ``GazeInference`` wraps this; parameters as
    ``AttentionParams``, angles rad, times s, checked there; ``scales`` not empty)."""

    def __init__(self, *, enabled: bool, head_share: float, eye_only_range: float,
                 eye_range: float, min_move: float, settle_angle: float, settle_s: float,
                 noise_exponent: float, confirm: bool, adapt: bool, scales: list[float],
                 prior_scale: float, evidence_cap: float, evidence_half_life_s: float
                 ) -> None: ...
    def step(self, now: float, direction: _Vec3, noise: float) -> _Vec3:
        """The estimated unit line of sight for the head's ``direction`` (any length) at
        ``now`` s, given Human-Head's noise ratio ``noise`` (1: clean; NaN/inf count as 1);
        all NaN, and the state unchanged, for a direction not finite or of length 0."""
    def estimate(self, h: _Vec3) -> _Vec3:
        """The unit ``h`` turned by the current eye offset times ``scale``."""
    def evidence(self, now: float, direction: _Vec3, seen: _Vec3) -> None:
        """A hand at the part seen along unit ``seen`` while the head looks along
        ``direction``, at ``now`` s: each scale is scored by its angle to the part."""
    @property
    def resting(self) -> bool: ...
    @property
    def scale(self) -> float: ...
    @property
    def movements(self) -> int: ...
    @property
    def undone(self) -> int: ...

class _Frame(Protocol):
    @property
    def positions(self) -> npt.NDArray[np.float32] | _F64: ...
    @property
    def valid(self) -> npt.NDArray[np.bool_]: ...

def index_tips(frames: Iterable[_Frame], left: int, right: int, /) -> list[_Vec3]:
    """The markers ``left`` and ``right`` (the index tips) of ``frames`` (``positions`` (M,
    3) float32/float64 m, ``valid`` (M,) bool), each the mean of its valid samples in frame
    order, m; a tip never seen is left out. ``ValueError`` naming the frame for arrays too
    short or of another shape or dtype."""

def arc_focus(position: _Vec3, head: _Vec3, est: _Vec3, targets: list[_Vec3],
              tolerance: float, /) -> tuple[int, float]:
    """``attended_focus``'s arc search: the scene point of ``targets`` m nearest in angle to
    the great-circle arc from the head's line of sight ``head`` to the estimate ``est`` (any
    length), seen from ``position`` m, if within ``tolerance`` rad: (index, angle rad), or
    (-1, NaN) for none or a degenerate arc (parallel, zero-length or non-finite directions);
    a scene point at ``position`` or not finite is skipped."""

def pointed_part(tips: list[_Vec3], parts: list[_Vec3], radius: float, /) -> int:
    """The index of the part of ``parts`` m an index tip of ``tips`` m is within ``radius``
    m of (the nearest, the last of equals), -1 for none."""

class FocusSettings:
    """How the hands, the arc and the line of sight settle the attended focus: an
    ``AttentionParams``' ``hand_tolerance`` (rad), ``arc_search`` and ``snap``, and a
    ``GazeFocusParams``' ``angular_tolerance`` (rad), ``fallback_distance`` (m) and
    ``min_depth`` (m), checked there. Built once, handed to every focus call."""
    def __init__(self, *, hand_tolerance: float, arc_search: bool, snap: bool,
                 angular_tolerance: float, fallback_distance: float,
                 min_depth: float) -> None: ...

def attended_focus(position: _Vec3, est: _Vec3, targets: list[_Vec3], n_parts: int,
                   pointed: int, head: _Vec3 | None, settings: FocusSettings, /
                   ) -> tuple[_Vec3, int, float]:
    """``actors.gaze.attention.attended_focus``: (point m, target index or -1, angle rad or
    NaN). ``ValueError`` for ``n_parts`` over ``len(targets)``."""

def attention_focus(frames: Iterable[_Frame], left: int, right: int, targets: list[_Vec3],
                    n_parts: int, position: _Vec3, est: _Vec3, head: _Vec3 | None,
                    radius: float, settings: FocusSettings, /
                    ) -> tuple[int, _Vec3, int, float]:
    """Gaze-Map's attended focus in one call: ``index_tips(frames, left, right)``, the part
    of ``targets[:n_parts]`` they point at (``pointed_part`` within ``radius``), then
    ``attended_focus`` with it: (pointed or -1, point m, target or -1, angle rad or NaN)."""

class ScenePoints:
    """Gaze-Map's scene points (native/src/scene.rs): markers ``first .. first + count`` of
    each frame, each averaged with time constant ``smoothing_s`` s (0 or less: the newest
    sample); a marker not valid in a frame keeps its average, one never seen (or gone NaN)
    starts from its next valid sample."""

    def __init__(self, first: int, count: int, smoothing_s: float) -> None: ...
    def update(self, positions: npt.NDArray[np.float32] | _F64,
               valid: npt.NDArray[np.bool_], now: float) -> list[_Vec3]:
        """One frame (``positions`` (M, 3) float32/float64 m, ``valid`` (M,) bool) at
        ``now`` s: the averaged points seen so far, m, in marker order. ``ValueError`` for
        arrays too short or of another shape, ``TypeError`` for another dtype."""

class SpectralVad:
    """Speaking's spectral voice-activity detector (native/src/speech.rs): ``window`` (n,)
    float64 is the analysis frame's window, ``band`` (n // 2 + 1,) bool the FFT bins in the
    speech band; ``sample_rate`` Hz, ``scale`` = 1 / (n sum window^2), ``rise`` the noise
    floor's factor per frame, ``snr`` the band energy over the floor that is loud (a ratio),
    ``min_energy`` per sample (full scale 1.0), ``min_band_ratio`` the band's share of the
    frame's energy, ``onset_frames`` loud frames before one is voiced."""

    def __init__(self, window: _F64, band: npt.NDArray[np.bool_], *, sample_rate: float,
                 scale: float, rise: float, snr: float, min_energy: float,
                 min_band_ratio: float, onset_frames: int) -> None: ...
    def feed(self, samples: _F64 | npt.NDArray[np.float32], now: float, /
             ) -> list[tuple[bool, float]]:
        """The block (1-D, float32 or float64) ending at ``now`` s: per complete frame
        (voiced, time of its last sample s)."""
    @property
    def noise_floor(self) -> float:
        """The tracked band energy (NaN before the first frame)."""
    @property
    def frames(self) -> int: ...

class GovernorCore:
    """The safety governor's per-joint state and step (native/src/safety.rs;
    ``actors/robovie/safety.py``'s ``SafetyGovernor`` holds one): limits ``lo``, ``hi``
    rad, ``vmax`` rad/s, ``amax`` rad/s², the start ``q0`` rad (within the limits), one value
    per joint each; the watchdog's ``watchdog_s`` s; steps shorter than ``min_dt_s`` s are
    ignored. Times in s. A wrong length or a joint index out of range is a ``ValueError``."""

    def __init__(self, lo: Sequence[float], hi: Sequence[float], vmax: Sequence[float],
                 amax: Sequence[float], q0: Sequence[float], watchdog_s: float,
                 min_dt_s: float) -> None: ...
    def __len__(self) -> int: ...
    def command(self, now: float, indices: Sequence[int], values: Sequence[float]) -> int:
        """Integrated targets ``values`` rad of joints ``indices``, clamped into the limits
        (a NaN holds); feeds the watchdog. Returns how many were clamped."""
    def reflex(self, now: float, indices: Sequence[int], values: Sequence[float],
               hold_s: float) -> int:
        """Reflex targets, clamped, winning until ``now + hold_s``; feeds the watchdog.
        Returns how many were clamped."""
    def drop_targets(self) -> None:
        """No targets on either path: every joint brakes to a stop."""
    def reset(self, now: float, current: Sequence[float] | None = None) -> None:
        """Restart every joint at ``current`` (n,) rad (a non-finite value, or None: where
        it is commanded), at rest, no targets; the watchdog holds until a fresh command."""
    def track_faults(self, error: Sequence[bool], positions: Sequence[float]) -> None:
        """(n,) hardware-error flags and measured positions rad: a joint whose error
        cleared restarts where it is (no motion); a faulted joint holds."""
    def step(self, now: float) -> tuple[tuple[float, ...], tuple[float, ...],
                                        tuple[int, ...], int]:
        """One cycle: (q (n,) rad within the limits, v (n,) rad/s, the indices of the
        joints restarted, in order, the watchdog: 0 fed, 1 holding, 2 tripped now)."""
    @property
    def q(self) -> tuple[float, ...]:
        """The commanded positions (n,) rad."""
    @property
    def v(self) -> tuple[float, ...]:
        """The commanded velocities (n,) rad/s."""
    @property
    def watchdog_tripped(self) -> bool: ...
    @property
    def watchdog_s(self) -> float: ...
    @watchdog_s.setter
    def watchdog_s(self, value: float) -> None: ...

# --- MCAP (eica_async/record/_mcap_scan.py) --------------------------------------------
class McapScanError(ValueError):
    """What is wrong with an MCAP file (the caller adds its name)."""

def mcap_scan(data: bytes, decompress: Callable[[str, bytes, int], bytes], encoding: str,
              ) -> tuple[list[tuple[int, bytes]], list[tuple[str, int, int, bytes]]]:
    """The data section of ``data`` (a whole MCAP file), every CRC checked:
    ``(records, entries)``: the header, channel and metadata records as ``(opcode, body)``
    in file order; the messages on channels of ``encoding`` as ``(topic, log_time ns,
    sequence, payload)`` in (log time, sequence) order. ``decompress(compression, data,
    uncompressed_size)`` unpacks a compressed chunk; what it raises comes back as raised.
    A message on a channel no record defines, a record running past its end, a CRC that
    fails: ``McapScanError``."""

# --- the codec's ndarray ext (eica_async/_core/codec.py) ----------------------------------
class NdarrayExt:
    """msgspec's ``ext_hook`` for ext ``code`` (``[dtype, shape, bytes]``): the array, made
    on a bytearray of its own. A payload over ``max_bytes``, another ext code, or what
    ``header`` (the general reader), ``dtype_of`` or numpy refuse: ``error``."""

    def __init__(self, code: int, max_bytes: int, error: type[Exception],
                 header: Callable[[memoryview], tuple[str, tuple[int, ...], bytearray]],
                 dtype_of: Callable[[str], Any]) -> None: ...
    def __call__(self, code: int, data: memoryview) -> Any: ...

# --- the virtual scheduler's queue (eica_async/_core/scheduler.py) -----------------------
class DeadlineQueue:
    """Entries ``(deadline, generation, handle)`` served in (deadline, insertion) order;
    deadlines in seconds, compared as floats are (-0.0 ties with 0.0; NaN goes last)."""

    def __init__(self) -> None: ...
    def push(self, when: float, generation: int, handle: Any, /) -> None:
        """Queue at ``when``, after the entries already there."""
    def push_first(self, when: float, generation: int, handle: Any, /) -> None:
        """Queue at ``when``, before the entries already there."""
    def pop(self) -> tuple[float, int, Any]:
        """The earliest entry, taken off; ``IndexError`` when empty."""
    def __len__(self) -> int: ...
