"""The device check's policy (``device:`` in a study file) and its one rule,
``device_problem``: strict values with the usual file/field/fix errors, defaults that take
every device, and the sentence a refused visitor reads."""

from __future__ import annotations

from typing import Any

import pytest
from pydantic import ValidationError

from backend.study.definitions import STUDY_CONFIG_DIR, load_study
from backend.study.definitions.device import (
    DEVICE_NOT_SUPPORTED,
    DeviceConfig,
    DeviceInfo,
    admit_device,
    device_info,
    device_problem,
)
from backend.study.definitions.stored import config_from_snapshot
from backend.study.errors import InvalidRequest, StudyClosed
from tests.study.definitions.test_config import parse, the_problem, variant

LAPTOP_ONLY = DeviceConfig(min_width=1000, min_height=600, small_screen="refuse",
                           pointer="fine")
PHONE = DeviceInfo(width=390, height=844, pointer="coarse", any_fine_pointer=False,
                   touch=True, hover=False)
LAPTOP = DeviceInfo(width=1366, height=768, pointer="fine", any_fine_pointer=True,
                    touch=False, hover=True)


def _device(**fields: Any) -> str:
    """The demo study with its ``device:`` block replaced by ``fields``."""
    return variant(lambda d: d.__setitem__("device", fields))


def _info(**changes: Any) -> DeviceInfo:
    return LAPTOP.model_copy(update=changes)


# --- the policy --------------------------------------------------------------------------------
def test_without_a_device_block_every_device_is_taken() -> None:
    config = parse(variant(lambda d: d.pop("device", None)))
    assert config.device == DeviceConfig()
    assert (config.device.small_screen, config.device.keyboard, config.device.pointer) == (
        "adapt", "optional", "any")
    assert (config.device.min_width, config.device.min_height) == (320, 480)
    assert not config.device.computer_only
    for info in (PHONE, LAPTOP, _info(width=200, height=200), _info(pointer="none",
                                                                      any_fine_pointer=False)):
        assert device_problem(config.device, info) is None


def test_a_study_version_stored_before_the_device_check_takes_every_device() -> None:
    snapshot = load_study(STUDY_CONFIG_DIR / "evaluation.yaml").model_dump(mode="json")
    snapshot.pop("device")
    assert config_from_snapshot(snapshot).device == DeviceConfig()


def test_the_shipped_studies_device_policies() -> None:
    demo = load_study(STUDY_CONFIG_DIR / "demo.yaml").device
    assert demo.small_screen == "adapt" and not demo.computer_only
    assert device_problem(demo, PHONE) is None
    for slug in ("evaluation", "data_collection"):
        lab = load_study(STUDY_CONFIG_DIR / f"{slug}.yaml").device
        assert lab == LAPTOP_ONLY and lab.computer_only
        assert device_problem(lab, PHONE) is not None
        assert device_problem(lab, LAPTOP) is None


def test_a_device_block_spelled_out_reads_back() -> None:
    config = parse(_device(min_width=1000, min_height=600, small_screen="refuse",
                           keyboard="required", pointer="fine"))
    assert config.device == DeviceConfig(min_width=1000, min_height=600,
                                         small_screen="refuse", keyboard="required",
                                         pointer="fine")


@pytest.mark.parametrize(("field", "value", "problem", "fix"), [
    ("min_width", 150, "150 is out of range", "use a value that is at least 200"),
    ("min_width", 5000, "5000 is out of range", "use a value that is at most 4000"),
    ("min_height", 100, "100 is out of range", "use a value that is at least 200"),
    ("min_width", "wide", "expected a whole number, got 'wide'", "write a whole number (CSS"),
    ("min_width", "1000", "expected a whole number, got '1000'", "write a whole number"),
    ("min_height", 600.5, "expected a whole number, got 600.5", "write a whole number"),
    ("min_width", True, "expected a whole number, got True", "write a whole number"),
    ("small_screen", "shrink", "'shrink' is not allowed", "use one of 'adapt' or 'refuse'"),
    ("keyboard", "yes", "'yes' is not allowed", "use one of 'optional' or 'required'"),
    ("keyboard", True, "True is not allowed", "use one of 'optional' or 'required'"),
    ("pointer", "mouse", "'mouse' is not allowed", "use one of 'any' or 'fine'"),
])
def test_a_bad_value_names_the_field_and_the_fix(field: str, value: Any, problem: str,
                                                 fix: str) -> None:
    fields: dict[str, Any] = {"small_screen": "refuse", field: value}
    if field == "small_screen":
        fields = {field: value}
    line = the_problem(_device(**fields), f"device.{field}")
    assert f"device.{field}: {problem}" in line and f". Fix: {fix}" in line, line


def test_an_unknown_key_suggests_the_right_one() -> None:
    line = the_problem(_device(min_widht=1000, small_screen="refuse"), "device.min_widht")
    assert "did you mean 'min_width'" in line and "allowed here:" in line


def test_a_minimum_without_refuse_is_reported_as_having_no_effect() -> None:
    text = _device(min_width=1000, min_height=600)
    width = the_problem(text, "device.min_width")
    assert "1000 has no effect with small_screen: adapt" in width
    assert "Fix: set small_screen: refuse to turn smaller windows away" in width
    assert "600 has no effect" in the_problem(text, "device.min_height")


# --- what the browser measured -----------------------------------------------------------------
@pytest.mark.parametrize("changes", [
    {"width": 0}, {"height": -1}, {"width": 100_001}, {"width": "390"}, {"width": 390.5},
    {"width": True}, {"pointer": "mouse"}, {"touch": "yes"}, {"hover": 1},
    {"any_fine_pointer": None}, {"screen": 5},
])
def test_a_measurement_out_of_bounds_or_of_the_wrong_kind_is_refused(
        changes: dict[str, Any]) -> None:
    sent = {**LAPTOP.model_dump(), **changes}
    with pytest.raises(ValidationError):
        DeviceInfo.model_validate(sent)
    with pytest.raises(InvalidRequest) as info:
        device_info(sent)
    assert info.value.detail["device"]  # names the fields


def test_a_measurement_with_a_field_missing_is_refused() -> None:
    sent = LAPTOP.model_dump()
    sent.pop("touch")
    with pytest.raises(InvalidRequest) as info:
        device_info(sent)
    assert info.value.detail == {"device": ["touch"]}


def test_nothing_measured_reads_as_none() -> None:
    assert device_info(None) is None


# --- the rule ----------------------------------------------------------------------------------
def test_a_phone_is_refused_by_a_laptop_only_study_with_the_reason() -> None:
    assert device_problem(LAPTOP_ONLY, PHONE) == (
        "This study needs a window at least 1000 x 600 pixels; yours is 390 x 844. "
        "This study needs a mouse or a trackpad; this device has only a touch screen.")
    assert device_problem(LAPTOP_ONLY, LAPTOP) is None


@pytest.mark.parametrize(("width", "height", "refused"), [
    (1000, 600, False), (999, 600, True), (1000, 599, True), (1920, 1080, False)])
def test_the_minimum_window_is_inclusive(width: int, height: int, refused: bool) -> None:
    problem = device_problem(LAPTOP_ONLY, _info(width=width, height=height))
    assert (problem is not None) is refused
    if refused:
        assert problem == (f"This study needs a window at least 1000 x 600 pixels; yours is "
                           f"{width} x {height}.")


def test_adapt_takes_a_small_window_whatever_the_minimum_would_be() -> None:
    adapt = DeviceConfig.model_construct(min_width=1000, min_height=600,
                                         small_screen="adapt", keyboard="optional",
                                         pointer="any")
    assert device_problem(adapt, PHONE) is None
    assert device_problem(DeviceConfig(small_screen="refuse"), _info(width=319)) is not None


def test_a_required_keyboard_turns_away_only_touch_only_devices() -> None:
    keyboard = DeviceConfig(keyboard="required")
    assert device_problem(keyboard, PHONE) == (
        "This study needs a keyboard; this device seems to have only a touch screen.")
    # a tablet whose only pointer is a finger, even without touch points reported
    assert device_problem(keyboard, _info(pointer="coarse", any_fine_pointer=False)) is not None
    # a touch laptop, a tablet with a trackpad, and keyboard navigation without a pointer
    assert device_problem(keyboard, _info(touch=True)) is None
    assert device_problem(keyboard, PHONE.model_copy(update={"any_fine_pointer": True})) is None
    assert device_problem(keyboard, _info(pointer="none", any_fine_pointer=False)) is None


def test_a_fine_pointer_is_needed_somewhere() -> None:
    fine = DeviceConfig(pointer="fine")
    assert device_problem(fine, PHONE) == (
        "This study needs a mouse or a trackpad; this device has only a touch screen.")
    assert device_problem(fine, _info(pointer="none", any_fine_pointer=False)) == (
        "This study needs a mouse or a trackpad; this device has no mouse or trackpad.")
    # a phone with a mouse plugged in has a fine pointer (its primary one is the finger)
    assert device_problem(fine, PHONE.model_copy(update={"any_fine_pointer": True})) is None


def test_admit_device_raises_the_refusal_and_passes_a_fitting_device() -> None:
    with pytest.raises(StudyClosed) as info:
        admit_device(LAPTOP_ONLY, PHONE.model_dump())
    assert info.value.code == DEVICE_NOT_SUPPORTED == "device_not_supported"
    assert info.value.detail == {"reason": str(info.value)}
    assert admit_device(LAPTOP_ONLY, LAPTOP.model_dump()) == LAPTOP
    assert admit_device(LAPTOP_ONLY, None) is None  # nothing measured: not refused
