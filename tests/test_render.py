"""The three scenarios render headless to a PNG and a GIF; the CLI rejects bad input cleanly."""

from __future__ import annotations

import pytest
from PIL import Image

from smaddpg_trl.envs import SCENARIOS
from smaddpg_trl.render import render
from tests.train.helpers import run_cli


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_render_writes_png_and_gif(tmp_path, scenario):
    png, gif = render(scenario, n_agents=3, seed=0, out=str(tmp_path), max_steps=4)
    assert Image.open(png).size[0] > 200
    with Image.open(gif) as im:
        assert im.n_frames == 5  # reset + 4 steps


@pytest.mark.parametrize("arg,msg", [("scenario=swarm", "unknown scenario 'swarm'"),
                                     ("n_agents=x", "n_agents must be a int"),
                                     ("colour=red", "unknown key 'colour'")])
def test_render_cli_bad_input_exits_2_without_traceback(tmp_path, arg, msg):
    r = run_cli("smaddpg_trl.render", arg, f"out={tmp_path}")
    assert r.returncode == 2
    assert msg in r.stderr and "Traceback" not in r.stderr
    assert not any(tmp_path.iterdir())  # nothing written
