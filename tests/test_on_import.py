"""What ``import mjworm`` does for a module only when that module is imported: the
Gymnasium ids, and mediapy's ffmpeg (imageio-ffmpeg's when mediapy finds none), so that
``mediapy.read_video`` reads the project's videos without a system ffmpeg. Each case runs
in a fresh interpreter, with a PATH of the test's choosing."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

WRITE_AND_READ = """
import numpy as np
video = np.zeros((3, 16, 16, 3), np.uint8)
mediapy.write_video(sys.argv[1], video, fps=10)
print(mediapy.read_video(sys.argv[1]).shape)
"""


def python(code: str, path: str, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PATH": path}
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code), *args], env=env,
                          capture_output=True, text=True, check=False)


@pytest.mark.parametrize("order", ["mjworm first", "mediapy first"])
def test_mediapy_reads_videos_without_a_system_ffmpeg(tmp_path, order):
    first, second = ("mjworm", "mediapy") if order == "mjworm first" else ("mediapy", "mjworm")
    code = textwrap.dedent(f"""
    import sys, imageio_ffmpeg
    import {first}
    import {second}
    assert mediapy._config.ffmpeg_name_or_path == imageio_ffmpeg.get_ffmpeg_exe()
    """) + WRITE_AND_READ
    done = python(code, str(tmp_path), str(tmp_path / "clip.mp4"))  # no ffmpeg on this PATH
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "(3, 16, 16, 3)"


def test_without_mjworm_mediapy_finds_no_ffmpeg(tmp_path):
    """The case the hook is for: the same script fails without ``import mjworm``."""
    done = python("import sys, mediapy" + WRITE_AND_READ, str(tmp_path), str(tmp_path / "c.mp4"))
    assert done.returncode != 0 and "ffmpeg" in done.stderr


def test_a_system_ffmpeg_is_left_alone(tmp_path):
    fake = tmp_path / "ffmpeg"
    fake.write_text("#!/bin/sh\nexit 0\n")
    fake.chmod(0o755)
    done = python("import mjworm, mediapy; print(mediapy._config.ffmpeg_name_or_path)",
                  str(tmp_path))
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ffmpeg"


def test_import_mjworm_stays_light_and_registers_gym_ids_later(tmp_path):
    code = """
    import sys
    import mjworm
    assert "mediapy" not in sys.modules and "gymnasium" not in sys.modules
    import gymnasium
    print(gymnasium.spec("mjworm/WormExample1-v0").entry_point)
    """
    done = python(code, os.environ.get("PATH", ""))
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "mjworm.suite.gym:WormEnv"
