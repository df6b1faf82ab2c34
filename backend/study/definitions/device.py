"""The device check: which devices a study takes (the ``device:`` block), what the welcome page
measured of a visitor's browser, and the one rule that turns a device away.

``device_problem`` is the only place that decides; entry (``participation/entry.py::enter``)
asks it before anything is written, for the welcome page's Start button and for the JSON API
alike. Pure: no I/O, no web.

* A *small screen* is a browser window narrower than ``min_width`` or lower than
  ``min_height`` (CSS pixels, measured when the visitor presses Start). ``small_screen:
  refuse`` turns it away; ``adapt`` (the default) lets it in, and the pages adapt to the window
  (the phone layout), so the minimum then has no effect.
* ``keyboard: required`` turns away a *touch-only* device: one with no fine pointer anywhere
  and a touch screen or a coarse pointer (a phone, a tablet without a trackpad). A browser
  cannot see a keyboard; a device with a mouse or trackpad is taken to have one, and so is a
  device with no pointer at all (keyboard navigation).
* ``pointer: fine`` turns away a device with no fine pointer (mouse, trackpad, pen) anywhere:
  touch-only devices, and devices with no pointer at all.
* Nothing measured (``None``: JavaScript off, or an API client such as the piloting bots that
  sends no ``device``) is not turned away.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal, Self

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from backend.study.definitions.files import Problem, rules_error
from backend.study.definitions.sections import _Frozen
from backend.study.errors import InvalidRequest, StudyClosed

DEVICE_NOT_SUPPORTED = "device_not_supported"  # the error code of a refused device
DEFAULT_MIN_WIDTH = 320  # the narrowest phones in portrait
DEFAULT_MIN_HEIGHT = 480
MAX_MEASURED_PX = 100_000  # a very large screen zoomed far out; anything above is not a window

SmallScreen = Literal["adapt", "refuse"]
Keyboard = Literal["optional", "required"]
PointerNeed = Literal["any", "fine"]
Pointer = Literal["fine", "coarse", "none"]


class DeviceConfig(_Frozen):
    """The study's device policy (``device:`` in the study file)."""

    min_width: int = Field(default=DEFAULT_MIN_WIDTH, ge=200, le=4000, strict=True,
                           description="CSS pixels of the browser window, 200 to 4000")
    min_height: int = Field(default=DEFAULT_MIN_HEIGHT, ge=200, le=3000, strict=True,
                            description="CSS pixels of the browser window, 200 to 3000")
    # refuse: the "please use a laptop or desktop computer" page; adapt: the phone layout
    small_screen: SmallScreen = "adapt"
    keyboard: Keyboard = "optional"
    pointer: PointerNeed = "any"

    @model_validator(mode="after")
    def _minimum_means_something(self) -> Self:
        if self.small_screen == "refuse":
            return self
        problems = [Problem((name,), f"{value} has no effect with small_screen: "
                            "adapt (smaller windows get the phone layout)",
                            f"set small_screen: refuse to turn smaller windows away, or "
                            f"remove `{name}:`")
                    for name, value, default in (("min_width", self.min_width, DEFAULT_MIN_WIDTH),
                                                 ("min_height", self.min_height,
                                                  DEFAULT_MIN_HEIGHT))
                    if value != default]
        if problems:
            raise rules_error(problems)
        return self

    @property
    def computer_only(self) -> bool:
        """Turns phones away: the welcome page then asks for a laptop or desktop computer."""
        return (self.small_screen == "refuse" or self.keyboard == "required"
                or self.pointer == "fine")


class DeviceInfo(BaseModel):
    """What the welcome page measured of the browser when Start was pressed (stored with the
    participant as ``participants.device``)."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)

    width: int = Field(ge=1, le=MAX_MEASURED_PX, description="window.innerWidth, CSS pixels")
    height: int = Field(ge=1, le=MAX_MEASURED_PX, description="window.innerHeight, CSS pixels")
    pointer: Pointer = Field(description="the primary pointer: (pointer: fine|coarse), else none")
    any_fine_pointer: bool = Field(description="(any-pointer: fine): a mouse, trackpad or pen")
    touch: bool = Field(description="navigator.maxTouchPoints > 0")
    hover: bool = Field(description="(hover: hover)")

    @property
    def touch_only(self) -> bool:
        """No fine pointer anywhere, and a touch screen or a coarse pointer: a phone or a
        tablet without a trackpad (taken to have no keyboard either)."""
        return not self.any_fine_pointer and (self.touch or self.pointer == "coarse")


def device_info(measured: Mapping[str, Any] | None) -> DeviceInfo | None:
    """A measured device from its stored or sent form; ``InvalidRequest`` when it is not one."""
    if measured is None:
        return None
    try:
        return DeviceInfo.model_validate(dict(measured))
    except ValidationError as error:
        fields = sorted({".".join(str(p) for p in e["loc"]) or "device"
                         for e in error.errors(include_url=False)})
        raise InvalidRequest("the measured device is not valid",
                             detail={"device": fields}) from None


def device_problem(config: DeviceConfig, info: DeviceInfo | None) -> str | None:
    """Why this study cannot be done on this device, in words for the visitor; ``None`` when
    it can (or nothing was measured)."""
    if info is None:
        return None
    reasons = []
    if config.small_screen == "refuse" and (info.width < config.min_width
                                            or info.height < config.min_height):
        reasons.append(f"This study needs a window at least {config.min_width} x "
                       f"{config.min_height} pixels; yours is {info.width} x {info.height}.")
    if config.pointer == "fine" and not info.any_fine_pointer:
        has = "only a touch screen" if info.touch_only else "no mouse or trackpad"
        reasons.append(f"This study needs a mouse or a trackpad; this device has {has}.")
    elif config.keyboard == "required" and info.touch_only:
        reasons.append("This study needs a keyboard; this device seems to have only a touch "
                       "screen.")
    return " ".join(reasons) or None


def admit_device(config: DeviceConfig, measured: Mapping[str, Any] | None) -> DeviceInfo | None:
    """The measured device if the study takes it; a device it does not take is refused with
    ``StudyClosed`` (code ``device_not_supported``, ``detail["reason"]`` the sentence shown)."""
    info = device_info(measured)
    reason = device_problem(config, info)
    if reason is not None:
        raise StudyClosed(reason, code=DEVICE_NOT_SUPPORTED, detail={"reason": reason})
    return info
