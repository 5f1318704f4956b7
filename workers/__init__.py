"""The workers, one package per kind, talking over zenoh (`workers.runtime`): `planning`
(shape-aware planning) and `control` (the learned controller); perception and the arm node
arrive with their issues. No worker imports another worker."""
