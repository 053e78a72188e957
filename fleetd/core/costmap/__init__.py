"""Layered costmaps in Nav2's value convention."""
