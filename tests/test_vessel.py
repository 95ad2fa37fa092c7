"""The vessel file: the suite's one description of the hull, its limits and its thrusters.

The default file must hold the paper's Northern Clipper (spec section 2, written out here as an
independent copy), every consumer must take its numbers from it, and a bad file is refused in one
line naming the file, the key and the value.
"""
import numpy as np
import pytest

from dps_common.marine import VesselConfig
from dps_common.thrusters import load_layout
from dps_common.vessel import default_vessel, load_vessel
from dps_sim.environment import EnvironmentConfig

PAPER_M = np.diag([5.3122e6, 8.2831e6, 3.7454e9])
PAPER_D = np.array([[5.0242e4, 0.0, 0.0], [0.0, 2.7229e5, -4.3933e6],
                    [0.0, -4.3933e6, 4.1894e8]])
PAPER_TAU_MAX = np.array([2.268e6, 2.272e6, 3.674e6])


def test_the_default_vessel_is_the_papers_northern_clipper():
    v = default_vessel()
    assert np.array_equal(v.M, PAPER_M) and np.array_equal(v.D, PAPER_D)
    assert np.array_equal(v.tau_max, PAPER_TAU_MAX)
    assert (v.length_m, v.beam_m, v.draught_m, v.mass_kg) == (82.0, 18.0, 4.6, 4.5915e6)
    assert len(v.layout) == 6 and v.layout.names[0] == "bow tunnel 1"


def test_every_consumer_takes_the_vessel_file():
    v = default_vessel()
    cfg = VesselConfig()
    assert np.array_equal(cfg.M, v.M) and np.array_equal(cfg.D, v.D)
    assert cfg.tau_max == tuple(v.tau_max) and cfg.tau_min == tuple(-v.tau_max)
    env = EnvironmentConfig()
    assert (env.L, env.B, env.T) == (v.length_m, v.beam_m, v.draught_m)
    assert load_layout("").names == v.layout.names           # '' is the vessel's layout
    assert load_layout(v.source).names == v.layout.names     # a vessel file is a layout file


def _write(tmp_path, text):
    base = open(default_vessel().source).read()
    f = tmp_path / "v.yaml"
    f.write_text(text(base))
    return f


@pytest.mark.parametrize("change,needle", [
    (lambda s: s.replace("tau_max: [2.268e+6", "tau_max: [2.268e6"),
     "tau_max[0] = '2.268e6': must be a number (YAML reads 5e6 as text: write 5.0e+6)"),
    (lambda s: s.replace("tau_max: [2.268e+6, 2.272e+6, 3.674e+6]", "tau_max: [1.0, 2.0]"),
     "tau_max = [1.0, 2.0]: must have shape (3,)"),
    (lambda s: s.replace("length_m: 82.0", "length_m: -82.0"),
     "dimensions.length_m = -82.0: must be finite and > 0"),
    (lambda s: s.replace("name: Northern Clipper\n", "name: Northern Clipper\nhull: 1\n"),
     "unknown key 'hull'"),
    (lambda s: s.replace("  M: [[", "  MM: [["), "model = "),
])
def test_a_bad_vessel_file_is_refused_in_one_line(tmp_path, change, needle):
    f = _write(tmp_path, change)
    with pytest.raises(ValueError) as err:
        load_vessel(f)
    text = str(err.value)
    assert needle in text and str(f) in text and "\n" not in text


def test_a_missing_vessel_file_names_itself(tmp_path):
    with pytest.raises(ValueError, match=r"nope.yaml: cannot read the vessel file"):
        load_vessel(tmp_path / "nope.yaml")
