"""The README's Python examples run as written, and give what their comments say."""

import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parent.parent / "README.md"


def _python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), re.S)


def test_the_readmes_python_examples_run_and_give_what_they_say():
    blocks = _python_blocks()
    assert len(blocks) == 2  # the fronts, then the core: a new one is tested here too
    fronts, core = {}, {}
    exec(compile(blocks[0], "README.md: the fronts", "exec"), fronts)
    try:
        frame = fronts["frame"]
        assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8  # "(480, 640, 3) uint8"
        assert fronts["vec"].num_envs == 64
        assert fronts["agents"].possible_agents == [f"uav_{i}" for i in range(4)]
    finally:
        fronts["env"].close()
        fronts["vec"].close()
    exec(compile(blocks[1], "README.md: the core", "exec"), core)
    meas, sim = core["meas"], core["sim"]
    assert meas.pos.shape == (64, 4, 3) and meas.reading.shape == (64, 4)
    assert sim.true_cluster().shape == (64, 16)
    # 10 s of 3 m/s along x, velocity-controlled from rest in the default gusts: 25 m on
    # average here (the start-up lag), with the pose's other point coordinates held.
    moved = sim.true_cluster()[:, :3] - core["C0"][:3]
    assert 20.0 < moved[:, 0].mean() < 30.0
    assert np.abs(moved[:, 1:].mean(axis=0)).max() < 1.0
