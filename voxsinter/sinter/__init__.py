"""Sintering models: isotropic contact flattening and Local Particle Rearrangement."""
