"""Names shared by the scene schema and its checks: wall sides, the object-name pattern, default colours."""

from __future__ import annotations

import re

SIDES = ("left", "right", "bottom", "top", "back", "front")
NAME = re.compile(r"^[A-Za-z0-9_\-]+$")
PALETTE = ("#ff8800", "#3399ff", "#66cc33", "#ee3366", "#ffdd33", "#aa66ff", "#33ddcc", "#ff66cc")
