"""Green compacts by sequential deposition."""
