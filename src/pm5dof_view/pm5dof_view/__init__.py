"""The machine in 3D and the live view: the scene (pure), its node, the Foxglove bridge."""
