"""The evaluation harness (issue 7, `hyreach eval`): the paper's Tables I-V in simulation,
every trial through the service (POST /reach, the WebSocket events), scored from the
simulator's truth by the arm node's evaluation-only `truth` verb.

Modules: `trials` (the seeded trial plan: scene seeds, goal phrases), `records` (one JSON line
per trial, resumable), `service` (running trials through a gateway, several arms at once),
`img2act` (the Img2Act baseline, in-process as the paper runs it), `stats` (Wilson
intervals), `tables`, `plots`, `run` (the command)."""
