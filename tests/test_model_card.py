"""Model cards: every shipped planner has one, and a card that is not its file's is refused."""

import json
import shutil
from pathlib import Path

import pytest

from trifinger_hrl.cli import build_parser
from trifinger_hrl.commands.common import given_options
from trifinger_hrl.planner.learned import MODEL_DIR, SHIPPED_MODELS
from trifinger_hrl.planner.model_card import ModelCardError, card_path, load_card
from trifinger_hrl.training.train_options import TrainOptions


@pytest.mark.parametrize("name", sorted(SHIPPED_MODELS))
def test_every_shipped_planner_has_its_card(name):
    npz = MODEL_DIR / Path(SHIPPED_MODELS[name]).with_suffix(".npz")
    card = load_card(npz)  # the checksum matches the shipped .npz
    assert card.variant in ("TP+CP", "TP+CP+DR")
    assert card.command.startswith("trifinger-hrl train") or card.command.startswith("make ")
    assert card.episodes > 0 and card.scores
    for score in card.scores:
        assert score.figure and score.command.startswith("trifinger-hrl ") and score.date


def test_a_card_that_is_missing_broken_or_another_files_is_refused(tmp_path):
    source = MODEL_DIR / "sac_tp_cp.npz"
    npz = tmp_path / "sac_tp_cp.npz"
    shutil.copy(source, npz)
    with pytest.raises(ModelCardError, match="no model card beside"):
        load_card(npz)
    card_path(npz).write_text("{not json")
    with pytest.raises(ModelCardError, match="not readable"):
        load_card(npz)
    shutil.copy(card_path(MODEL_DIR / "sac_tp_cp_dr.npz"), card_path(npz))
    with pytest.raises(ModelCardError, match="describes another file"):
        load_card(npz)
    data = json.loads(card_path(MODEL_DIR / "sac_tp_cp.npz").read_text()) | {"extra": 1}
    card_path(npz).write_text(json.dumps(data))
    with pytest.raises(ModelCardError, match="unknown fields"):
        load_card(npz)


@pytest.mark.parametrize(
    "options",
    [
        TrainOptions(),
        TrainOptions(out=Path("runs/x"), dr=False, seed=3, steps=40, envs=2, gamma=0.5),
        TrainOptions(backend="mujoco", episodes=300, envs=100, dr_ranges="map", tp_start=True),
    ],
)
def test_the_command_a_card_records_parses_back_to_the_same_options(options):
    words = options.command().split()
    assert words[:2] == ["trifinger-hrl", "train"]
    args = build_parser("train").parse_args(words[1:])
    given = given_options(args, TrainOptions)
    envs = args.processes if args.processes is not None else args.episodes_per_round
    if envs is not None:
        given["envs"] = envs
    assert TrainOptions(**given) == options
