"""The project's YAML reader (vision_hover/yaml_loader.py): YAML 1.2's exponent floats, nothing else
changed from PyYAML's safe loader."""

from __future__ import annotations

import math

import yaml
from hypothesis import given
from hypothesis import strategies as st

from vision_hover import yaml_loader
from vision_hover.config import apply_override
from vision_hover.evaluation.estimator_comparison import check_grids

finite = st.floats(allow_nan=False, allow_infinity=False)


@given(finite)
def test_every_float_spelling_reads_back_as_the_same_float(x: float) -> None:
    for text in (repr(x), f"{x:.17e}", f"{x:.17E}", f"{x:.17g}", f"{x:+.16e}"):
        assert yaml_loader.load(text) == x, text


@given(st.integers(min_value=-10**6, max_value=10**6), st.integers(min_value=-300, max_value=300))
def test_exponent_forms_that_yaml_1_1_reads_as_text_are_floats(mantissa: int, exponent: int) -> None:
    text = f"{mantissa}e{exponent}"
    value = yaml_loader.load(text)
    assert isinstance(value, float) and value == float(text)
    assert isinstance(yaml.safe_load(text), str)  # what plain PyYAML does, and why the loader exists


@given(st.text(max_size=12))
def test_anything_that_is_not_an_exponent_float_resolves_as_the_safe_loader_does(text: str) -> None:
    try:
        expected = yaml.safe_load(text)
    except yaml.YAMLError:
        return
    try:
        float(text.replace("_", ""))
        is_number = True
    except ValueError:
        is_number = False
    if is_number and ("e" in text.lower()) and not isinstance(expected, float | int):
        return  # the one difference: an exponent float YAML 1.1 reads as text
    got = yaml_loader.load(text)
    assert type(got) is type(expected)
    assert got == expected or (isinstance(got, float) and math.isnan(got) and math.isnan(expected))


def test_words_and_yaml_1_1_scalars_are_unchanged() -> None:
    for text in ("e5", "1e", "abc", "1_000", ".5", "0x1f", "1:30", ".inf", "true", "null", "2001-12-14", "1.5"):
        assert yaml_loader.load(text) == yaml.safe_load(text), text


def test_a_set_value_and_a_study_grid_take_an_exponent_float() -> None:
    raw: dict = {}
    apply_override(raw, "sensors.gyro.noise_std=2e-4")
    assert raw == {"sensors": {"gyro": {"noise_std": 2e-4}}}
    grids = yaml_loader.load("mekf: {pixel_sigma: [1], gyro_noise: [2e-4], bias_walk: [1e-5], accel_noise: [1]}")
    check_grids(grids)  # refused before: '2e-4' was the string '2e-4'
