"""Seeing and comparing: the player, GIFs, structural diffs and run reports."""
