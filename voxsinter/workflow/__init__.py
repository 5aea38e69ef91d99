"""Scenes, studies, results folders and the command line."""
