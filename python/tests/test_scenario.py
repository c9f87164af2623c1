"""Scenario construction, overrides and typed scenario errors."""

from pathlib import Path

import pytest

import paboc

REPO = Path(__file__).resolve().parents[2]


def test_constructors_agree():
    a = paboc.Scenario.paper()
    b = paboc.Scenario.from_file(REPO / "scenarios" / "paper.toml")
    c = paboc.Scenario.from_toml((REPO / "scenarios" / "paper.toml").read_text())
    assert a.kind == b.kind == c.kind == "paper"
    assert a.n_followers == 6 and a.n_leaders == 3
    assert a.to_dict()["followers"] == b.to_dict()["followers"] == c.to_dict()["followers"]
    assert c.file == "<string>"
    m = paboc.Scenario.microgrid()
    assert m.kind == "microgrid" and m.n_followers == 4 and m.n_leaders == 0
    assert paboc.Scenario.from_file(REPO / "scenarios" / "microgrid.toml").kind == "microgrid"


def test_set_in_place_and_with_copy():
    sc = paboc.Scenario.paper()
    before = [f["q_gain"] for f in sc.to_dict()["followers"]]
    assert before == [1.0] * 6
    sc.set("gains.q", 2)
    assert [f["q_gain"] for f in sc.to_dict()["followers"]] == [2.0] * 6
    sc2 = sc.with_(attack__0__kappa=0.1, leader__1__x0=[1, 2])
    assert sc2.overrides == ["gains.q=2", "attack[0].kappa=0.1", "leader[1].x0=[1, 2]"]
    assert sc.overrides == ["gains.q=2"]
    d = sc2.to_dict()
    assert d["attacks"][0]["signal"]["kappa"] == [0.1, 0.1]
    assert d["leaders"][1]["x0"] == [1.0, 2.0]
    # to_toml is what was validated: it parses back to the same scenario.
    again = paboc.Scenario.from_toml(sc2.to_toml())
    assert again.to_dict()["leaders"] == d["leaders"]
    # A mapping with dotted keys works like keywords.
    assert sc.with_({"simulation.protocol": "standard"}).to_dict()["simulation"]["protocol"] == "standard"


def test_wrong_type_names_key_and_line():
    sc = paboc.Scenario.paper()
    with pytest.raises(paboc.ScenarioError) as ei:
        sc.set("gains.q", "big")
    e = ei.value
    assert isinstance(e, paboc.PabocError)
    assert e.field == "gains.q"
    assert e.line == 99 and e.file.endswith("paper.toml>")
    assert "expected a number" in str(e)
    # The failed set left the scenario unchanged.
    assert sc.overrides == []


def test_unknown_key_and_index_errors():
    sc = paboc.Scenario.paper()
    with pytest.raises(paboc.ScenarioError) as ei:
        sc.with_({"gains.qq": 1.0})
    assert "gains.qq" in str(ei.value)
    with pytest.raises(paboc.ScenarioError) as ei:
        sc.with_({"attack[99].kappa": 1.0})
    assert "out of range" in str(ei.value) and ei.value.field == "attack[99].kappa"
    with pytest.raises(paboc.ScenarioError):
        sc.with_({"gains": 1.0})


def test_validation_errors_carry_location():
    text = (REPO / "scenarios" / "paper.toml").read_text().replace(
        "A = [[-2.0, 1.0], [0.0, -3.0]]", "A = [[-2.0, 1.0]]"
    )
    with pytest.raises(paboc.ScenarioError) as ei:
        paboc.Scenario.from_toml(text, file="mine.toml")
    e = ei.value
    assert e.file == "mine.toml" and e.line > 0 and e.column > 0
    assert "A" in e.field


def test_unreadable_file():
    with pytest.raises(paboc.ScenarioError) as ei:
        paboc.Scenario.from_file("/nonexistent/x.toml")
    assert ei.value.line == 0 and "cannot read" in str(ei.value)


def test_wrong_kind_is_an_error():
    with pytest.raises(paboc.ScenarioError):
        paboc.check(paboc.Scenario.microgrid())
    with pytest.raises(paboc.ScenarioError):
        paboc.microgrid(paboc.Scenario.paper())
