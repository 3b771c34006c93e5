"""Clips into the bench: sanity report and placement of a real clip in a room."""
