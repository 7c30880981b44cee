"""Sugar-mill reducer preset (Sun, Wu, Yan & Zhao, Table 1): kinematic consistency checks (independent of the geometry code)."""

import math

from gearjax import config


def test_sugar_mill_table1_consistency():
    cfg = config.load_preset("ngw3-sugar-mill")
    ratio = 1.0
    assert [s["name"] for s in cfg["stage"]] == ["I", "II", "III"]
    for st in cfg["stage"]:
        z = st["teeth"]
        assert st["n_planets"] == 3
        assert (z["sun"] + z["ring"]) % st["n_planets"] == 0  # assembly condition
        assert z["sun"] + 2 * z["planet"] == z["ring"]  # standard (non-shifted) coaxiality of teeth
        ratio *= 1 + z["ring"] / z["sun"]  # Willis: ring fixed, sun in, carrier out
    assert math.isclose(ratio, 145.2, rel_tol=2e-3), ratio


def test_presets_listed():
    names = config.list_presets()
    assert "ngw3-sugar-mill" in names
