"""Small test data shared by the rover and dashboard tests."""

# An 11x19 farm: a river on the west, a road across with a gap, a shed, a headland of
# bare ground south and east (room for a rover to turn); start and target on the crop.
FARM = [
    "~.cccccccccccccc...",
    "~.cccccccccccccc...",
    "~.cccc##cccccccc...",
    "~.cccccccccccccc...",
    "~.=====c========...",
    "~.cccccccccccccc...",
    "~.cccccccccccccc...",
    "~.cccccccccccccc...",
    "~..................",
    "~..................",
    "~..................",
]
FARM_START, FARM_TARGET = (0, 2), (7, 15)
