"""The Img2Act baseline (Kamtikar et al. 2022, the paper's baseline): a CNN from the tip-camera
image and a goal image to the nine actuations, one network per scene, trained on images
collected by the same sweep as the pose controller. It needs the goal image at inference, as in
the paper.

Modules: `data` (collection and file format), `model` (the CNN), `policy` (checkpoint I/O and
prediction), `train`, `run` (closed loop, `reach_with_img2act`, evaluation), `goal_config`
(evaluation-only goal configurations for goal images). Checkpoints: `checkpoints/<scene>.pt`.
"""
