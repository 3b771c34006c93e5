"""MuJoCo side of the bench: avatar model, kinematic probe, root residual, offscreen render."""
