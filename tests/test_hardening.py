"""What a run means, its limits and the one-line errors of the simulate CLI (the hardening issue)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from tdcsym import SimConfig, simulate
from tdcsym.simulator import CHATTER_LIMIT, SATURATION_LIMIT, verdict


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "tdcsym.simulate", *args], capture_output=True, text=True,
                          timeout=300)


@pytest.mark.parametrize("args, needle", [
    (["--T", "1e6"], "at least 2 are needed"),           # was: 24 GB allocated, killed
    (["--period", "1e5"], "exceed max_samples"),          # was: 2.2 GiB allocation failure
    (["--T", "20"], "at least 2 are needed"),             # was: a CasADi assertion traceback
    (["--T", "10"], "gives 1 sample"),                    # was: 'stable, rms 0', NaN in JSON
    (["--plot", "runfile"], "unknown file type"),         # was: wrote runfile.png, said runfile
    (["--plot", "/nonexistent/x.png"], "does not exist"),  # was: a traceback after the run
    (["--kT", "1", "2"], "kT must be a number or 3 numbers"),
])
def test_bad_input_is_one_line_before_the_work(args, needle):
    proc = _cli(*args)
    assert proc.returncode == 2 and needle in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_saturated_run_is_not_called_tracking():
    proc = _cli("--T", "0.01", "--alpha", "4", "--kT", "10", "--period", "2")
    assert proc.returncode == 0 and proc.stdout.startswith("saturated:")
    data = json.loads(_cli("--T", "0.01", "--alpha", "4", "--kT", "10", "--period", "2", "--json").stdout)
    assert data["verdict"] == "saturated" and data["stable"] is True


def test_json_has_no_nan_even_for_a_lost_run():
    proc = _cli("--T", "0.01", "--alpha", "0.01", "--json")
    data = json.loads(proc.stdout, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    assert data["verdict"] == "lost" and data["stable"] is False


def test_verdict_thresholds():
    assert verdict(False, None, None) == "lost"
    assert verdict(True, 0.0, SATURATION_LIMIT + 0.01) == "saturated"
    assert verdict(True, CHATTER_LIMIT * 2, 0.0) == "chatters"
    assert verdict(True, CHATTER_LIMIT / 2, SATURATION_LIMIT / 2) == "tracks"
    good = simulate(SimConfig(T=0.01, alpha=1.0, period=2.0))
    assert good.verdict == "tracks" and good.summary()["verdict"] == "tracks"


def test_numbers_and_array_likes_are_accepted():
    c = SimConfig(T=np.float64(0.001), alpha=np.float32(1.0), kT=np.array([1, 2, 3]), Kp=np.int64(100))
    assert c.kT == (1.0, 2.0, 3.0) and isinstance(c.alpha, float) and c.Kp == 100.0
    assert SimConfig(kT=[2]).kT == 2.0
    hash(c)  # still a valid key


@pytest.mark.parametrize("bad", [dict(mass_error=True), dict(alpha=True), dict(alpha=math.nan),
                                 dict(kT="1"), dict(max_samples=1.5), dict(T=0.001, period=1e4)])
def test_bad_config_names_the_field(bad):
    with pytest.raises(ValueError, match="SimConfig"):
        SimConfig(**bad)


def test_limits_can_be_raised():
    c = SimConfig(T=0.001, period=2000.0, max_samples=3_000_000, max_memory_mb=10_000)
    assert c.samples == 2_000_000 and c.estimated_mb > 100
