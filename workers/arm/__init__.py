"""The arm node: an `ArmBackend` served on zenoh (`hyreach/arm/<arm_id>/<verb>`), and the
`ZenohArm` proxy that implements `ArmBackend` on the client side, so workers never import the
simulator or a vendor SDK."""
