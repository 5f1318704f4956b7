"""The Img2Act baseline (Kamtikar et al. 2022, the paper's baseline): a CNN from the tip-camera
image and a goal image to the nine actuations, trained per scene on images collected by the
same sweep as the pose controller. It needs the goal image at inference, as in the paper.

Modules: `data` (collection and file format), `model` (the CNN), `train`, `run` (closed-loop
execution and evaluation).
"""
