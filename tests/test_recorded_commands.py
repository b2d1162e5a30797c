"""The policies answer a committed recording as they did when it was made.

``tests/data/commands_seed3.npz`` holds every input that ``heuristic`` and ``sac`` were
given over the first 1 500 ticks of trajectory seed 3 on PyBullet and on MuJoCo, and
every command they answered (``python tests/record_commands.py record
tests/data/commands_seed3.npz --steps 1500 --seed 3 --inputs-only``). Fed the same
inputs, this checkout's policies must answer the same commands to 1e-6 N·m and rad and
change phase at the same ticks: the open-loop check, which neither chaos in the closed
loop nor another processor's rounding can blur. A change of the controller that changes
them on purpose records the file again and says why in the changelog.
"""

from pathlib import Path

import record_commands

RECORDING = Path(__file__).resolve().parent / "data" / "commands_seed3.npz"


def test_the_policies_answer_the_recording_as_recorded(capsys):
    assert record_commands.replay(str(RECORDING), seed=3, tolerance=1e-6)
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 4 and all(line.endswith(": ok") for line in lines)
    assert all("1499 ticks" in line for line in lines)  # no command after the last tick
