"""Perception from the tip camera alone: exploration viewpoints, multi-view RGB reconstruction,
the occupancy grid, natural-language goal detection and 3-D localisation."""
