"""PIANC presets: values as printed in the table, the sway and 2012 statistics, overrides."""

from __future__ import annotations

from pathlib import Path

import pytest

import vesselmotion.criteria as criteria_package
from shared_data import SHARED
from vesselmotion.criteria import CriteriaError, berth_criteria, find_preset, load_presets
from vesselmotion.criteria.presets import Criterion
from vesselmotion.errors import FormatError

PACKAGED = Path(criteria_package.__file__).with_name("pianc_criteria.csv")

# Rows copied by hand from ../shared/pianc_criteria.csv:
# (ship type, handling) -> surge, sway, heave [m], roll, pitch, yaw [deg]; None = empty cell.
TABLE = {
    ("Fishing vessels 10-3000 GRT", "Elevator crane"): (0.15, 0.15, None, None, None, None),
    ("Fishing vessels 10-3000 GRT", "Lift-on/off"): (1.0, 1.0, 0.4, 3, 3, 3),
    ("Freighters and coasters <10000 DWT", "Quay cranes"): (1.0, 1.2, 0.8, 3, 1, 2),
    ("Ferries and Ro-Ro", "Rail ramp"): (0.1, 0.1, 0.4, 1, 1, None),
    ("General cargo 5000-10000 DWT", "-"): (2.0, 1.5, 1.0, 5, 2, 3),
    ("Container vessels", "100% efficiency"): (1.0, 0.6, 0.8, 3, 1, 1),
    ("Container vessels", "50% efficiency"): (2.0, 1.2, 1.2, 6, 2, 1.5),
    ("Dry bulk 30000-150000 DWT", "Conveyor belt"): (5.0, 2.5, None, None, None, 3),
    ("Gas tankers", "Loading arms"): (2.0, 2.0, None, 2, 2, 2),
}
DOF_ORDER = ("surge", "sway", "heave", "roll", "pitch", "yaw")


def test_the_packaged_table_is_the_shared_one() -> None:
    shared = SHARED / "pianc_criteria.csv"
    if not shared.exists():
        pytest.skip(f"shared table not found at {shared}")
    assert PACKAGED.read_bytes() == shared.read_bytes()


def test_header_says_what_the_loader_does() -> None:
    header = " ".join(ln.lstrip("# ") for ln in PACKAGED.read_text().splitlines() if ln.startswith("#"))
    assert "peak-to-peak, except sway, which is zero-to-peak" in header
    assert "significant motion amplitude, surge and sway only" in header


def test_every_row_is_loaded() -> None:
    presets = load_presets()
    assert len(presets) == 18
    assert len({p.key for p in presets}) == 18


@pytest.mark.parametrize(("key", "values"), list(TABLE.items()), ids=[" / ".join(k) for k in TABLE])
def test_values_match_the_table(key: tuple[str, str], values: tuple) -> None:
    preset = find_preset(*key)
    for dof, expected in zip(DOF_ORDER, values):
        if expected is None:
            assert dof not in preset.criteria, f"{dof} has an empty cell"
            continue
        crit = preset.criteria[dof]
        assert crit.limit == pytest.approx(expected)
        # PIANC 1995: peak-to-peak, but sway zero-to-peak.
        assert crit.statistic == ("zero_to_peak" if dof == "sway" else "peak_to_peak")
        assert crit.unit == ("m" if dof in ("surge", "sway", "heave") else "deg")


def test_pianc_2012_container_row_is_significant_amplitude() -> None:
    preset = find_preset("Container vessels (PIANC 2012)", "95% efficiency")
    assert set(preset.criteria) == {"surge", "sway"}
    for dof in ("surge", "sway"):
        assert preset.criteria[dof] == Criterion(dof, 0.4, "significant_amplitude")


def test_lookup_is_case_insensitive_and_unknowns_list_the_choices() -> None:
    assert find_preset("container VESSELS", "100% Efficiency").criteria["heave"].limit == 0.8
    with pytest.raises(CriteriaError, match="known handlings: 100% efficiency; 50% efficiency"):
        find_preset("Container vessels", "75% efficiency")
    with pytest.raises(CriteriaError, match="known: .*Oil tankers"):
        find_preset("Cruise ships", "-")


def test_overrides_replace_add_and_remove() -> None:
    preset = find_preset("Container vessels", "100% efficiency")
    crit = berth_criteria(preset, {
        "heave": 1.1,                                            # new limit, statistic kept
        "sway": {"statistic": "significant_amplitude"},          # statistic, limit kept
        "yaw": None,                                             # no yaw criterion at this berth
    })
    assert crit["heave"] == Criterion("heave", 1.1, "peak_to_peak")
    assert crit["sway"] == Criterion("sway", 0.6, "significant_amplitude")
    assert "yaw" not in crit
    assert crit["surge"] == preset.criteria["surge"]
    assert list(crit) == ["surge", "sway", "heave", "roll", "pitch"]
    # The preset itself is untouched.
    assert preset.criteria["heave"].limit == 0.8 and "yaw" in preset.criteria


def test_override_of_an_empty_cell_uses_the_rows_statistic() -> None:
    preset = find_preset("Fishing vessels 10-3000 GRT", "Elevator crane")
    crit = berth_criteria(preset, {"heave": 0.5, "roll": {"limit": 2, "statistic": "zero_to_peak"}})
    assert crit["heave"] == Criterion("heave", 0.5, "peak_to_peak")
    assert crit["roll"] == Criterion("roll", 2.0, "zero_to_peak")
    assert berth_criteria(None, {"sway": 0.3})["sway"] == Criterion("sway", 0.3, "peak_to_peak")


def test_empty_berth() -> None:
    assert dict(berth_criteria(None)) == {}
    assert dict(berth_criteria(None, {})) == {}


@pytest.mark.parametrize(("overrides", "message"), [
    ({"swell": 1.0}, "unknown DOFs 'swell'"),
    ({"heave": 0.0}, "finite number > 0"),
    ({"heave": -1}, "finite number > 0"),
    ({"heave": "1.0"}, "must be a number"),
    ({"heave": True}, "must be a number"),
    ({"heave": {"statistic": "rms"}}, "statistic for heave must be one of"),
    ({"heave": {"limit": 1, "window": 600}}, "not window"),
])
def test_bad_overrides(overrides: dict, message: str) -> None:
    with pytest.raises(CriteriaError, match=message):
        berth_criteria(find_preset("Container vessels", "100% efficiency"), overrides)


def test_override_of_a_missing_criterion_needs_a_limit() -> None:
    preset = find_preset("Oil tankers", "Loading arms")
    with pytest.raises(CriteriaError, match="needs a 'limit'"):
        berth_criteria(preset, {"roll": {"statistic": "peak_to_peak"}})


def test_malformed_table(tmp_path: Path) -> None:
    header = "ship_type,handling,statistic,surge_m,sway_m,heave_m,yaw_deg,pitch_deg,roll_deg\n"
    bad = tmp_path / "bad.csv"
    bad.write_text("# comment\n" + header + "A,b,peak_to_peak,1,x,,,,\n")
    with pytest.raises(FormatError, match=r"bad.csv: line 3.sway_m: a number > 0 or empty, got 'x'"):
        load_presets(bad)
    bad.write_text(header + "A,b,rms,1,,,,,\n")
    with pytest.raises(FormatError, match="line 2.statistic"):
        load_presets(bad)
    bad.write_text(header + "A,b,peak_to_peak,1,,,,,\nA,b,peak_to_peak,2,,,,,\n")
    with pytest.raises(FormatError, match="appears twice"):
        load_presets(bad)
    bad.write_text("ship_type,handling,surge_m\nA,b,1\n")
    with pytest.raises(FormatError, match="missing statistic"):
        load_presets(bad)
    bad.write_text(header)
    assert load_presets(bad) == ()
