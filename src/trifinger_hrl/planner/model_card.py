"""A model card beside every planner ``X.npz``: ``X.card.json``, what the planner was
trained on, with which command and code, and what it scores.

``train`` writes one beside its ``best_model.npz`` each time the best model changes; the
shipped planners' cards are in ``trifinger_hrl/models``. A card names the checksum of
its ``.npz``, so a card that does not belong to the file beside it is refused.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, fields
from pathlib import Path

from trifinger_hrl.atomic import write_text_atomic
from trifinger_hrl.errors import TrifingerHrlError


class ModelCardError(TrifingerHrlError, ValueError):
    """A model card that is missing, unreadable or not the card of its ``.npz``."""


@dataclass(frozen=True)
class Score:
    """One measured figure and the command that produced it."""

    figure: str  # e.g. "−1380.3 ± 141.3 (mean ± s.e. of 10), 0.1 drops per episode"
    command: str
    date: str  # YYYY-MM-DD of the measurement


@dataclass(frozen=True)
class ModelCard:
    variant: str  # "TP+CP" or "TP+CP+DR"
    command: str  # the command that trained it
    training: dict  # the training options as resolved for that run (``TrainOptions``)
    policy_config: dict  # the ``PolicyConfig`` its training episodes ran under (``as_dict``)
    code_commit: str | None  # of the code that trained it (``provenance.code_commit``)
    episodes: int  # training episodes behind it
    decisions: int  # contact decisions behind it
    scores: tuple[Score, ...]
    npz_sha256: str  # of the ``.npz`` it describes
    notes: str = ""

    def write(self, npz_path: str | Path) -> Path:
        """Write the card beside ``npz_path`` (atomically)."""
        path = card_path(npz_path)
        write_text_atomic(path, json.dumps(asdict(self), indent=2, ensure_ascii=False) + "\n")
        return path


def card_path(npz_path: str | Path) -> Path:
    path = Path(npz_path)
    return path.with_name(path.stem + ".card.json")


def file_sha256(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def load_card(npz_path: str | Path) -> ModelCard:
    """The card of ``npz_path``.

    Raises:
        ModelCardError: the card is missing, malformed, or made for another file.
    """
    path = card_path(npz_path)
    try:
        data = json.loads(path.read_text())
        data["scores"] = tuple(Score(**score) for score in data["scores"])
        names = {f.name for f in fields(ModelCard)}
        if not set(data) <= names:
            raise TypeError(f"unknown fields {sorted(set(data) - names)}")
        card = ModelCard(**data)
    except FileNotFoundError:
        raise ModelCardError(f"no model card beside {npz_path}: expected {path}") from None
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise ModelCardError(f"model card {path} is not readable: {err}") from None
    if card.npz_sha256 != file_sha256(npz_path):
        raise ModelCardError(f"model card {path} describes another file than {npz_path}")
    return card
