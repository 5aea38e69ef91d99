"""Core types and helpers: the Compact, contacts, pair geometry, sizes, Measures, validation,
atomic files."""
