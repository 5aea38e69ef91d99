"""Measuring compacts: geometry on the spheres themselves and stereology on images."""
