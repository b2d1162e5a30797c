"""Record the commands of short episodes, to check that a refactor changed nothing.

    python tests/record_commands.py record OUT.npz [--steps 6000] [--seed 3] [--inputs-only]
    python tests/record_commands.py compare BEFORE.npz AFTER.npz
    python tests/record_commands.py replay BEFORE.npz [--tolerance 1e-6]

``record`` runs ``heuristic`` and ``sac`` on PyBullet and MuJoCo (nominal dynamics,
``sample_trajectory(seed)``) and stores every tick's commanded torque and joint
targets, and the score; it also stores what the policy was given each tick (joint
states, the camera's pose, timestamp and confidence), what it answered, and its
phase changes. ``compare`` says, array by array, whether two recordings are
bit-identical (NaN equal to NaN) and prints the largest difference where not.
``replay`` feeds a recording's observations to this checkout's policies and checks
that they answer the recorded commands (to ``--tolerance`` N·m and rad) and change
phase at the same ticks: the open-loop check, which chaos in the closed loop cannot
blur. Run ``record`` on each commit (for example in a ``git worktree``) and compare.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

POLICIES = ("heuristic", "sac")
BACKENDS = ("pybullet", "mujoco")


def record(path: str, steps: int, seed: int, inputs_only: bool = False) -> None:
    import trifinger_hrl
    from trifinger_hrl.platform.safety import SIMULATION_SAFETY
    from trifinger_hrl.runtime.episode import run_episode
    from trifinger_hrl.runtime.tick_log import TickLogger
    from trifinger_hrl.task import sample_trajectory

    arrays = {}
    for backend in BACKENDS:
        for name in POLICIES:
            log = TickLogger(steps)
            policy = trifinger_hrl.load_policy(name)
            inputs = _record_inputs(policy, steps)
            result = run_episode(
                policy,
                sample_trajectory(seed),
                trifinger_hrl.make_platform(backend),
                steps,
                on_tick=log,
                safety_config=SIMULATION_SAFETY,
            )
            logged = log.arrays()
            arrays[f"{backend}_{name}_torque"] = logged["command_torque"]
            arrays[f"{backend}_{name}_position"] = logged["command_position"]
            arrays[f"{backend}_{name}_score"] = np.array(result.score)
            for key, values in inputs.items():
                arrays[f"{backend}_{name}_act_{key}"] = values[: inputs["n"][0]]
            arrays[f"{backend}_{name}_phases"] = np.array(
                [(time_s, phase) for time_s, phase in policy.phase_changes], dtype=object
            ).astype(str)
            print(f"{backend:8s} {name:10s} score {result.score:.4f}", flush=True)
    if inputs_only:  # what ``replay`` reads, compressed: a recording small enough to commit
        kept = {k: v for k, v in arrays.items() if "_act_" in k or k.endswith("_phases")}
        np.savez_compressed(path, **kept)
    else:
        np.savez(path, **arrays)
    print(f"written: {path}")


def _record_inputs(policy, steps: int) -> dict[str, np.ndarray]:
    """Wrap the policy's answer (``act_batch`` of one episode where it has one, else
    ``act``) so that every call's inputs and answer land in arrays."""
    arrays = {
        "n": np.zeros(1, dtype=int),
        "t": np.zeros(steps, dtype=int),
        "q": np.zeros((steps, 9)),
        "dq": np.zeros((steps, 9)),
        "cube_pos": np.zeros((steps, 3)),
        "cube_quat": np.zeros((steps, 4)),
        "stamp": np.zeros(steps),
        "confidence": np.zeros(steps),
        "torque": np.zeros((steps, 9)),
        "position": np.full((steps, 9), np.nan),
    }

    def store(t, q, dq, cube_pos, cube_quat, stamp, confidence, torque, position):
        k = arrays["n"][0]
        arrays["t"][k] = t
        arrays["q"][k], arrays["dq"][k] = q, dq
        arrays["cube_pos"][k], arrays["cube_quat"][k] = cube_pos, cube_quat
        arrays["stamp"][k], arrays["confidence"][k] = stamp, confidence
        arrays["torque"][k] = torque
        if position is not None:
            arrays["position"][k] = position
        arrays["n"][0] = k + 1

    if hasattr(policy, "act_batch"):
        act_batch = policy.act_batch

        def recording_act_batch(t, robots, camera):
            commands = act_batch(t, robots, camera)
            store(
                t,
                robots.position_rad[0],
                robots.velocity_radps[0],
                camera.position_m[0],
                camera.orientation_xyzw[0],
                camera.timestamp_s[0],
                camera.confidence[0],
                commands.torque_Nm[0],
                commands.position_rad[0],
            )
            return commands

        policy.act_batch = recording_act_batch
        return arrays
    act = policy.act

    def recording_act(t, robot_observation, camera_observation):
        command = act(t, robot_observation, camera_observation)
        pose = camera_observation.filtered_object_pose
        store(
            t,
            robot_observation.position,
            robot_observation.velocity,
            pose.position,
            pose.orientation,
            camera_observation.cameras[0].timestamp,
            pose.confidence,
            command.torque,
            command.position,
        )
        return command

    policy.act = recording_act
    return arrays


def replay(path: str, seed: int, tolerance: float) -> bool:
    """Feed the recorded inputs to this checkout's policies; compare the answers."""
    from types import SimpleNamespace

    import trifinger_hrl
    from trifinger_hrl.task import sample_trajectory

    with np.load(path) as archive:  # each read of an npz member decompresses it again
        recording = dict(archive)
    same = True
    for backend in BACKENDS:
        for name in POLICIES:
            key = f"{backend}_{name}_act_"
            policy = trifinger_hrl.load_policy(name)
            policy.reset(sample_trajectory(seed))
            worst_torque = worst_position = 0.0
            for k, t in enumerate(recording[key + "t"]):
                robot_observation = SimpleNamespace(
                    position=recording[key + "q"][k], velocity=recording[key + "dq"][k]
                )
                pose = SimpleNamespace(
                    position=recording[key + "cube_pos"][k],
                    orientation=recording[key + "cube_quat"][k],
                    confidence=recording[key + "confidence"][k],
                )
                camera_observation = SimpleNamespace(
                    filtered_object_pose=pose,
                    cameras=[SimpleNamespace(timestamp=recording[key + "stamp"][k])],
                )
                command = policy.act(int(t), robot_observation, camera_observation)
                position = np.full(9, np.nan) if command.position is None else command.position
                worst_torque = max(
                    worst_torque, float(np.abs(command.torque - recording[key + "torque"][k]).max())
                )
                recorded = recording[key + "position"][k]
                if np.isnan(position).any() != np.isnan(recorded).any():
                    worst_position = np.inf
                elif not np.isnan(recorded).any():
                    worst_position = max(worst_position, float(np.abs(position - recorded).max()))
            phases = np.array(
                [(time_s, phase) for time_s, phase in policy.phase_changes], dtype=object
            ).astype(str)
            same_phases = np.array_equal(phases, recording[f"{backend}_{name}_phases"])
            ok = worst_torque <= tolerance and worst_position <= tolerance and same_phases
            same = same and ok
            print(
                f"{backend:8s} {name:10s} {len(recording[key + 't'])} ticks: largest difference "
                f"torque {worst_torque:.3g} N·m, position {worst_position:.3g} rad; "
                f"phases {'same' if same_phases else 'DIFFER'}: {'ok' if ok else 'FAILED'}"
            )
    return same


def compare(before: str, after: str) -> bool:
    a, b = np.load(before), np.load(after)
    same = sorted(a.files) == sorted(b.files)
    for key in sorted(a.files):
        if key not in b.files:
            print(f"{key}: missing in {after}")
            continue
        if np.array_equal(a[key], b[key], equal_nan=a[key].dtype.kind == "f"):
            print(f"{key}: bit-identical")
        elif a[key].dtype.kind in "fi" and a[key].shape == b[key].shape:
            same = False
            print(f"{key}: differs, largest |difference| {np.nanmax(np.abs(a[key] - b[key])):.3g}")
        else:
            same = False
            print(f"{key}: differs")
    return same


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    rec = sub.add_parser("record")
    rec.add_argument("out")
    rec.add_argument("--steps", type=int, default=6000)
    rec.add_argument("--seed", type=int, default=3)
    rec.add_argument("--inputs-only", action="store_true", help="only what replay reads")
    cmp_ = sub.add_parser("compare")
    cmp_.add_argument("before")
    cmp_.add_argument("after")
    rep = sub.add_parser("replay")
    rep.add_argument("recording")
    rep.add_argument("--seed", type=int, default=3, help="the seed the recording was made with")
    rep.add_argument("--tolerance", type=float, default=1e-6)
    args = parser.parse_args(argv)
    if args.command == "record":
        record(args.out, args.steps, args.seed, args.inputs_only)
        return 0
    if args.command == "replay":
        return 0 if replay(args.recording, args.seed, args.tolerance) else 1
    return 0 if compare(args.before, args.after) else 1


if __name__ == "__main__":
    sys.exit(main())
