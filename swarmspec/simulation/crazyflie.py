"""The `crazyflie` plant: every robot a Crazyflie on crazyflow's MuJoCo/JAX model, on CPU.

Each robot is one drone of a `crazyflow.Sim` (its default drone, the Crazyflie 2.1
Brushless, with first-principles dynamics at 500 Hz) hovering at `ALTITUDE`. Its commanded
planar velocity goes to the drone's own state controller (Mellinger, 100 Hz) as a velocity
setpoint: at every controller tick the setpoint is [x, y, ALTITUDE] where the drone is now,
with the command as its velocity, so the controller tracks the velocity (the firmware's
velocity mode) and holds the altitude. The plant reports the drones' x, y positions and
velocities.

Why a server process: crazyflow needs SCIPY_ARRAY_API=1 before scipy is first imported in
the process, and swarmspec imported scipy long before a plant is chosen (the assignment,
the monitor). A child process started with the variable set is right wherever the plant is
built: `swarmspec simulate`, a campaign's Dask workers, a test, a notebook. It also keeps
crazyflow's side effects away from the user: mujoco.mjx prints to stdout when imported and
MuJoCo writes MUJOCO_LOG.TXT into the working directory, so the child runs in a temporary
folder with its output in a log there (its last lines are in any error). One server per
swarm size is kept for the life of this process, so a campaign's worker pays the import
and the JIT compilation once, not per run.

The protocol, over the child's stdin and stdout: a request is one byte (`R`: start at
these positions; `S`: fly this command) and float64s; every answer is `K` or `E` (an
error, UTF-8 text), a uint32 byte count and the payload.
"""

from __future__ import annotations

import atexit
import importlib.util
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import IO, Any, BinaryIO

import numpy as np

from swarmspec import locations
from swarmspec.record import PlantInfo
from swarmspec.simulation.contract import PlantError

ALTITUDE = 1.0
"""Metres above the floor the drones fly at."""
PHYSICS_HZ = 500
STATE_HZ = 100
"""The rate of the drones' state controller: every command is held for whole ticks of it."""
WARMUP_S = 1.0
"""Hover time at the start positions before the run starts, so it starts from a steady hover."""
SPEED_OVERSHOOT = 0.4
"""The envelope: measured on the model, a drone's speed exceeds its largest command by at
most 36 % (a full reversal at 3 m/s; steps 13 %, right-angle turns 14 %; 0.5-5 m/s,
docs/flying.md), so it stays within 1.4 max_speed while the commands stay within max_speed."""
FALLEN = 0.5 * ALTITUDE
"""Below this altitude a drone has lost its height (above ~3 m/s a hard manoeuvre tilts it
past what its thrust can hold): the run stops, since the floor is no planar question."""
MISSING = ("--plant crazyflie needs crazyflow, which is not installed: install "
           "swarmspec[crazyflie] (pip install 'swarmspec[crazyflie]')")
_REQUEST, _ANSWER = struct.Struct("<c"), struct.Struct("<cI")
_STEPS = struct.Struct("<I")


class CrazyflieError(PlantError):
    """The Crazyflie model failed (the message has its log's last lines)."""


def problem(dt: float) -> str | None:
    """Why the crazyflie plant cannot fly a run at step `dt` (None: it can)."""
    if importlib.util.find_spec("crazyflow") is None:
        return MISSING
    ticks = dt * STATE_HZ
    if ticks < 1 - 1e-9 or abs(ticks - round(ticks)) > 1e-6:
        return (f"--plant crazyflie holds each command for whole ticks of the drones' "
                f"{STATE_HZ} Hz state controller: --dt must be a whole multiple of "
                f"{1 / STATE_HZ:g} s (0.01, 0.02, 0.05, 0.1, ...), not {dt:g}")
    return None


class CrazyfliePlant:
    """The swarm as Crazyflies (see the module docstring); borrows a server while it flies."""

    def __init__(self, robots: int, dt: float) -> None:
        self.ticks = int(round(dt * STATE_HZ))
        self.info = PlantInfo("crazyflie", SPEED_OVERSHOOT, (
            ("altitude_m", ALTITUDE), ("drone", "cf21B_500"), ("physics_hz", PHYSICS_HZ),
            ("state_controller_hz", STATE_HZ)))
        self.dt = dt
        self._server = _borrow(robots)
        self._velocity = np.zeros((robots, 2))
        self._steps = 0
        self.altitudes = (ALTITUDE, ALTITUDE)
        """The lowest and highest altitude any drone flew at (m), since `start`."""

    @property
    def startup(self) -> dict[str, float]:
        """Seconds the server took to import crazyflow, build the model and JIT-compile."""
        return self._server.startup

    def start(self, positions: np.ndarray) -> np.ndarray:
        self._steps = 0
        state = self._server.call(b"R", np.asarray(positions, dtype=float))
        self.altitudes = (float(state[:, 2].min()), float(state[:, 2].max()))
        return self._read(state, None)

    def move(self, positions: np.ndarray, command: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        before = self._velocity
        state = self._server.call(b"S", np.asarray(command, dtype=float), steps=self.ticks)
        self._steps += 1
        return self._read(state, command), before

    def _read(self, state: np.ndarray, command: np.ndarray | None) -> np.ndarray:
        """The x, y positions of a server's state (robots, 6: x, y, z, vx, vy, vz); keeps
        the velocities and the altitude range, and stops the run if a drone fell."""
        z = state[:, 2]
        self.altitudes = (min(self.altitudes[0], float(z.min())),
                          max(self.altitudes[1], float(z.max())))
        i = int(np.argmin(z))
        if z[i] < FALLEN:
            speed = float(np.linalg.norm(command[i])) if command is not None else 0.0
            raise CrazyflieError(
                f"drone {i} fell to {z[i]:.2f} m (it flies at {ALTITUDE:g} m) at t = "
                f"{self._steps * self.dt:.2f} s, commanded {speed:.2f} m/s: the Crazyflie "
                "cannot fly these commands (it holds its altitude through reversals up to "
                "about 2 m/s); a lower max_speed keeps it in the air")
        self._velocity = state[:, 3:5].copy()
        return state[:, 0:2].copy()

    def close(self) -> None:
        _give_back(self._server)


class _Server:
    """One child process flying `robots` drones (`python -m swarmspec.simulation.crazyflie`)."""

    def __init__(self, robots: int) -> None:
        self.robots = robots
        self.folder = Path(tempfile.mkdtemp(prefix="swarmspec-crazyflie-"))
        self.log = self.folder / "crazyflie.log"
        package_root = str(Path(__file__).resolve().parents[2])  # a zip on a Dask worker too
        env = {**os.environ, "SCIPY_ARRAY_API": "1",
               "PYTHONPATH": os.pathsep.join(p for p in (package_root,
                                                         os.environ.get("PYTHONPATH")) if p)}
        env.setdefault("JAX_PLATFORMS", "cpu")  # no GPU probing: the model runs on CPU
        # JAX's persistent compilation cache, beside swarmspec's compiled modules: the next
        # process compiles the model's step in ~3 s instead of ~10
        env.setdefault("JAX_COMPILATION_CACHE_DIR", str(locations.cache_dir() / "jax"))
        with self.log.open("wb") as log:
            self.process = subprocess.Popen(
                [sys.executable, "-m", "swarmspec.simulation.crazyflie", str(robots)],
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=log, cwd=self.folder,
                env=env)
        timings = self._answer()
        self.startup = {"import_s": float(timings[0]), "build_s": float(timings[1]),
                        "jit_s": float(timings[2])}

    def call(self, op: bytes, values: np.ndarray, *, steps: int | None = None) -> np.ndarray:
        """Send one request; the drones' state it answers, (robots, 6): x, y, z, vx, vy, vz."""
        assert self.process.stdin is not None
        message = _REQUEST.pack(op) + (b"" if steps is None else _STEPS.pack(steps))
        try:
            self.process.stdin.write(message + np.ascontiguousarray(values, "<f8").tobytes())
            self.process.stdin.flush()
        except OSError:
            raise self._failure() from None
        return self._answer().reshape(self.robots, 6)

    def _answer(self) -> np.ndarray:
        assert self.process.stdout is not None
        head = _read_exactly(self.process.stdout, _ANSWER.size)
        if head is None:
            raise self._failure()
        kind, size = _ANSWER.unpack(head)
        payload = _read_exactly(self.process.stdout, size)
        if payload is None:
            raise self._failure()
        if kind == b"E":
            self.close()
            raise CrazyflieError(payload.decode("utf-8", "replace"))
        return np.frombuffer(payload, "<f8")

    def _failure(self) -> CrazyflieError:
        """The error for a server that stopped answering, with its log's last lines."""
        code = self.process.wait(timeout=30)
        tail = self.log.read_text("utf-8", "replace").strip().splitlines()[-8:]
        self.close()
        return CrazyflieError(f"the Crazyflie model stopped (exit status {code}); the last "
                              "lines of its log:\n  " + "\n  ".join(tail or ["(empty)"]))

    @property
    def alive(self) -> bool:
        return self.process.poll() is None

    def close(self) -> None:
        """End the child (closing its stdin ends its loop) and remove its folder."""
        if self.process.stdin is not None and not self.process.stdin.closed:
            try:
                self.process.stdin.close()
            except OSError:
                pass
        try:
            self.process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
        if self.process.stdout is not None:
            self.process.stdout.close()
        shutil.rmtree(self.folder, ignore_errors=True)


def _read_exactly(stream: IO[bytes], size: int) -> bytes | None:
    """`size` bytes, or None if the stream ends first."""
    data = stream.read(size)
    return data if data is not None and len(data) == size else None


_idle: dict[int, list[_Server]] = {}
_all: list[_Server] = []


def _borrow(robots: int) -> _Server:
    """An idle server for this swarm size, or a new one."""
    idle = _idle.setdefault(robots, [])
    while idle:
        server = idle.pop()
        if server.alive:
            return server
    server = _Server(robots)
    _all.append(server)
    return server


def _give_back(server: _Server) -> None:
    if server.alive:
        _idle.setdefault(server.robots, []).append(server)


@atexit.register
def _close_all() -> None:
    for server in _all:
        server.close()


# ----------------------------------------------------------------------------------------
# The server: runs in the child, where SCIPY_ARRAY_API=1 was set before anything started.


class _Flight:
    """The crazyflow simulation of the child process."""

    def __init__(self, robots: int) -> None:
        import warnings

        t0 = time.perf_counter()
        import jax
        import jax.numpy as jnp
        from crazyflow import Control, Sim  # type: ignore[import-untyped]
        from crazyflow.control.transform import (  # type: ignore[import-untyped]
            motor_force2rotor_vel,
        )
        from crazyflow.dynamics import load_params  # type: ignore[import-untyped]
        from crazyflow.sim.functional import state_control  # type: ignore[import-untyped]

        t1 = time.perf_counter()
        with warnings.catch_warnings():
            # MuJoCo warns that crazyflow attaches the drone's spec with an empty prefix: a
            # remark about saving the scene, which crazyflow never does
            warnings.simplefilter("ignore", UserWarning)
            self.sim = Sim(n_drones=robots, control=Control.state, freq=PHYSICS_HZ,
                           state_freq=STATE_HZ, device="cpu")
        params = load_params(self.sim.dynamics, self.sim.drone)
        weight = float(params["mass"]) * -float(params["gravity_vec"][2])
        self._hover = jnp.asarray(motor_force2rotor_vel(np.full(4, weight / 4),
                                                        params["rpm2thrust"]))
        self._jnp = jnp
        step, physics_steps = self.sim._step, PHYSICS_HZ // STATE_HZ
        base = jnp.zeros((1, robots, 16)).at[..., 2].set(ALTITUDE).at[..., 12].set(1.0)

        def tick(data: Any, velocity: Any, anchor: Any, hold: Any) -> Any:
            """One state-controller period towards the setpoint [x, y, ALTITUDE] with
            velocity `velocity`, where (x, y) is the drone's own position (hold 0: no
            position error, so the controller tracks the velocity alone, as the firmware's
            velocity mode does) or `anchor` (hold 1: it holds that point)."""
            here = data.states.pos[..., 0:2]
            setpoint = base.at[..., 0:2].set(hold * anchor + (1.0 - hold) * here)
            setpoint = setpoint.at[..., 3:5].set(velocity)
            return step(state_control(data, setpoint), n_steps=physics_steps)

        self._tick = jax.jit(tick)  # one dispatch per tick, no round trip to the host
        t2 = time.perf_counter()
        self.start(np.zeros((robots, 2)) + np.arange(robots)[:, None])  # compiles reset, step
        self.fly(np.zeros((robots, 2)), 1)
        self.timings = (t1 - t0, t2 - t1, time.perf_counter() - t2)

    def start(self, xy: np.ndarray) -> np.ndarray:
        """Every drone hovering at rest over `xy`, after WARMUP_S of holding that point."""
        sim, jnp = self.sim, self._jnp
        sim.reset()
        position = np.column_stack([xy, np.full(len(xy), ALTITUDE)])
        states = sim.data.states.replace(
            pos=jnp.asarray(position)[None], vel=jnp.zeros_like(sim.data.states.vel),
            rotor_vel=jnp.broadcast_to(self._hover, sim.data.states.rotor_vel.shape))
        sim.data = sim.data.replace(states=states)
        anchor, still = jnp.asarray(xy)[None], jnp.zeros((1, len(xy), 2))
        for _ in range(int(round(WARMUP_S * STATE_HZ))):
            sim.data = self._tick(sim.data, still, anchor, 1.0)
        return self.state()

    def fly(self, velocity: np.ndarray, ticks: int) -> np.ndarray:
        """Track `velocity` (robots, 2) for `ticks` state-controller periods."""
        v = self._jnp.asarray(velocity)[None]
        for _ in range(ticks):
            self.sim.data = self._tick(self.sim.data, v, v, 0.0)
        return self.state()

    def state(self) -> np.ndarray:
        s = self.sim.data.states
        return np.concatenate([np.asarray(s.pos[0]), np.asarray(s.vel[0])], axis=1)


def _send(out: BinaryIO, kind: bytes, payload: bytes) -> None:
    out.write(_ANSWER.pack(kind, len(payload)) + payload)
    out.flush()


def _serve(robots: int) -> int:
    """Answer requests until the client closes stdin."""
    answers = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)  # anything else written to stdout (mujoco.mjx prints) goes to the log
    requests = sys.stdin.buffer
    try:
        flight = _Flight(robots)
    except ImportError as exc:
        _send(answers, b"E", f"{MISSING} ({exc})".encode())
        return 1
    except Exception as exc:  # noqa: BLE001 (the client shows it; a traceback is in the log)
        import traceback

        traceback.print_exc()
        _send(answers, b"E", f"crazyflow could not build the model: {type(exc).__name__}: "
                             f"{exc}".encode())
        return 1
    _send(answers, b"K", np.asarray(flight.timings, "<f8").tobytes())
    size = robots * 2 * 8
    while op := requests.read(1):
        steps = _STEPS.unpack(requests.read(_STEPS.size))[0] if op == b"S" else 0
        values = np.frombuffer(requests.read(size), "<f8").reshape(robots, 2)
        state = flight.start(values) if op == b"R" else flight.fly(values, steps)
        _send(answers, b"K", np.ascontiguousarray(state, "<f8").tobytes())
    return 0


if __name__ == "__main__":
    sys.exit(_serve(int(sys.argv[1])))
