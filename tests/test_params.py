from dataclasses import dataclass

import pytest

from lmpdem.errors import ConfigError, InputError
from lmpdem.params import Params, load_toml, param


@dataclass(frozen=True)
class P(Params):
    size_m: float = param(0.01, unit="m", doc="a size", lo=0.0, lo_open=True, hi=1.0)
    count: int = param(3, doc="a count", lo=1, hi=10)
    kind: str = param("a", doc="a kind", choices=("a", "b"))
    dt_s: float | None = param(None, unit="s", doc="optional", lo=0.0, lo_open=True)


def test_defaults_and_hashable():
    p = P()
    assert p.size_m == 0.01 and hash(p) == hash(P())


@pytest.mark.parametrize("kw, words", [
    ({"size_m": 0.0}, ["size_m", "0.0", "(0, 1]"]),
    ({"size_m": -1}, ["size_m", "-1"]),
    ({"count": 2.5}, ["count", "whole number"]),
    ({"count": 0}, ["count", "[1, 10]"]),
    ({"kind": "c"}, ["kind", "'c'", "a, b"]),
    ({"size_m": "big"}, ["size_m", "not a number"]),
    ({"dt_s": 0.0}, ["dt_s", "0.0"]),
    ({"size_m": float("nan")}, ["size_m", "finite"]),
])
def test_bad_values_name_value_and_range(kw, words):
    with pytest.raises(InputError) as ei:
        P(**kw)
    for w in words:
        assert w in str(ei.value)


def test_unknown_key_is_an_error_naming_it_and_the_source():
    with pytest.raises(ConfigError, match=r"'sise_m'.*in cfg.toml.*size_m"):
        P.from_mapping({"sise_m": 1.0}, source="cfg.toml")


def test_toml_errors(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_toml(tmp_path / "none.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("size_m = = 3\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_toml(bad)
    good = tmp_path / "good.toml"
    good.write_text("size_m = 0.5\ncount = 4\n")
    assert P.from_mapping(load_toml(good), source=str(good)) == P(size_m=0.5, count=4)


def test_describe_lists_unit_default_range():
    text = P.describe()
    assert "size_m [m] = 0.01  range (0, 1]" in text
    assert "one of a|b" in text
