"""The shipped SAC actors in numpy: SB3's actions, no torch at run time, clear errors."""

import copy
import functools
import subprocess
import sys

import numpy as np
import pytest

from cli_helpers import assert_bad_input, cli
from trifinger_hrl.planner.learned import (
    MODEL_DIR,
    SHIPPED_MODELS,
    InvalidModelError,
    load_sac_model,
)
from trifinger_hrl.planner.numpy_actor import NumpyActor
from trifinger_hrl.planner.observation import OBS_DIM, OBS_HIGH, OBS_LOW
from trifinger_hrl.planner.policies import load_policy
from trifinger_hrl.training.actor_export import export_actor

SB3_ATOL = 1e-5  # SB3 evaluates in float32: measured up to 1.5e-6 from the exact actions
EXACT_ATOL = 1e-12  # the same network evaluated in float64


@functools.cache
def sb3_model(name: str):
    return load_sac_model(MODEL_DIR / SHIPPED_MODELS[name])


def shipped_actor_path(name: str):
    return (MODEL_DIR / SHIPPED_MODELS[name]).with_suffix(".npz")


def assert_same_arrays(actor: NumpyActor, other: NumpyActor) -> None:
    arrays, others = actor.arrays(), other.arrays()
    assert arrays.keys() == others.keys()
    for key, array in arrays.items():
        assert array.dtype == others[key].dtype and np.array_equal(array, others[key]), key


@pytest.fixture(scope="module")
def observations():
    rng = np.random.default_rng(0)
    return rng.uniform(OBS_LOW, OBS_HIGH, (1000, OBS_DIM)).astype(np.float32)


@pytest.mark.parametrize("name", SHIPPED_MODELS)
def test_shipped_actor_gives_sb3_deterministic_actions(name, observations):
    import torch

    model = sb3_model(name)
    actions = NumpyActor.load(shipped_actor_path(name))(observations)
    expected, _ = model.predict(observations, deterministic=True)
    assert actions.dtype == np.float64 and actions.shape == expected.shape
    assert np.max(np.abs(actions - expected)) < SB3_ATOL
    # what is left is SB3's float32 rounding: its network evaluated in float64 agrees
    network = copy.deepcopy(model.policy.actor).double()
    with torch.no_grad():
        inputs = torch.as_tensor(observations, dtype=torch.float64)
        mean = network.mu(network.latent_pi(network.features_extractor(inputs))).numpy()
    assert np.max(np.abs(actions - model.policy.unscale_action(np.tanh(mean)))) < EXACT_ATOL


@pytest.mark.parametrize("name", SHIPPED_MODELS)
def test_shipped_actor_is_the_export_of_the_shipped_model(name):
    assert_same_arrays(NumpyActor.load(shipped_actor_path(name)), export_actor(sb3_model(name)))


def test_shipped_policies_load_and_act_without_torch():
    names = ["default", *SHIPPED_MODELS]
    script = f"""
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('torch', 'stable_baselines3'):
            raise ImportError('blocked: ' + name)
sys.meta_path.insert(0, Block())
import numpy as np
from trifinger_hrl.planner.policies import load_policy
for name in {names!r}:
    action = load_policy(name).planner(np.zeros({OBS_DIM}, np.float32))
    assert action.shape == (6,) and np.all(np.abs(action) <= 1.0), action
assert 'torch' not in sys.modules and 'stable_baselines3' not in sys.modules
print('no torch')
"""
    proc = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    assert "no torch" in proc.stdout


def _changed(**changes):
    """The shipped ``sac`` actor's arrays with ``changes`` (``None`` drops a key)."""

    def write(path):
        arrays = NumpyActor.load(shipped_actor_path("sac")).arrays()
        for key, value in changes.items():
            if value is None:
                del arrays[key]
            else:
                arrays[key] = value
        np.savez(path, **arrays)

    return write


def _bytes(content: bytes):
    return lambda path: path.write_bytes(content)


def _npy(path):
    with path.open("wb") as handle:
        np.save(handle, np.zeros(3))


BAD_FILES = {
    "missing": (lambda path: None, "does not exist"),
    "not npz": (_bytes(b"weights, honestly"), "is not an .npz file"),
    "npy": (_npy, "is not an .npz file"),
    "truncated": (
        lambda path: path.write_bytes(shipped_actor_path("sac").read_bytes()[:5000]),
        "is not an .npz file",
    ),
    "pickled": (_changed(activation=np.array(["relu"], dtype=object)), "cannot be read"),
    "missing key": (_changed(mu_bias=None), "lacks mu_bias"),
    "missing layer": (_changed(hidden_bias_1=None), "lacks hidden_bias_1"),
    "shape": (
        _changed(mu_weight=np.zeros((64, 6), np.float32)),
        "mu has weight (64, 6) and bias (6,) after 64 inputs",
    ),
    "non-finite": (_changed(mu_bias=np.full(6, np.nan, np.float32)), "finite"),
    "version": (_changed(format_version=np.array(2)), "format version 2; this code reads 1"),
    "version type": (_changed(format_version=np.array("1")), "format_version must be a single"),
    "activation": (_changed(activation=np.array("gelu")), "unknown activation 'gelu'"),
    "observation dim": (
        _changed(
            hidden_weight_0=np.zeros((64, 17), np.float32),
            observation_low=np.zeros(17, np.float32),
            observation_high=np.ones(17, np.float32),
        ),
        "observation_dim 17 and action_dim 6; this code's planner has 16 and 6",
    ),
    "observation bounds": (
        _changed(observation_high=2 * OBS_HIGH),
        "observation bounds differ from this code's OBS_LOW/OBS_HIGH",
    ),
    "action bounds": (_changed(action_high=np.full(6, 2, np.float32)), "action bounds differ"),
    "action scale": (
        _changed(learned_action_scale=np.array(0.25)),
        "learned_action_scale 0.25; this code's LEARNED_ACTION_SCALE is 0.5",
    ),
}


@pytest.mark.parametrize("case", BAD_FILES)
def test_bad_actor_file_is_a_one_line_error(tmp_path, case):
    write, needle = BAD_FILES[case]
    path = tmp_path / "actor.npz"
    write(path)
    with pytest.raises(InvalidModelError) as info:
        NumpyActor.load(path)
    message = str(info.value)
    assert needle in message and str(path) in message and "\n" not in message


def test_bad_actor_file_through_load_policy(tmp_path):
    path = tmp_path / "actor.npz"
    _changed(format_version=np.array(7))(path)
    with pytest.raises(InvalidModelError, match="format version 7"):
        load_policy(f"sac:{path}")


@pytest.mark.slow
def test_export_actor_cli_round_trip(tmp_path):
    out = tmp_path / "actor.npz"
    proc = cli("export-actor", str(MODEL_DIR / SHIPPED_MODELS["sac-nodr"]), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert f"written: {out}" in proc.stdout
    assert [p.name for p in tmp_path.iterdir()] == ["actor.npz"]  # no temporary file left
    policy = load_policy(f"sac:{out}")
    assert isinstance(policy.planner, NumpyActor)
    assert_same_arrays(policy.planner, NumpyActor.load(shipped_actor_path("sac-nodr")))


def test_export_actor_cli_refuses_bad_input(tmp_path):
    model = str(MODEL_DIR / SHIPPED_MODELS["sac"])
    assert_bad_input(cli("export-actor", str(tmp_path / "missing.zip")), "does not exist")
    assert_bad_input(
        cli("export-actor", model, "--out", str(tmp_path / "actor.txt")), "must end in .npz"
    )
    assert_bad_input(
        cli("export-actor", model, "--out", str(tmp_path / "none" / "actor.npz")),
        "folder for the actor does not exist",
    )
    assert not any(tmp_path.iterdir())
