"""Sintering models: isotropic contact flattening, the mass-conserving variant and Local Particle
Rearrangement."""
