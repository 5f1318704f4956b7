"""Shape-aware planning for the hybrid arm: feasibility over the whole backbone (rigid strict,
soft up to tau contacts), hybrid IK, RRT*, shortcutting."""
