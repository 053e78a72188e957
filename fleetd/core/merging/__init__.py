"""Map merging: per-robot grids brought into one shared frame and fused."""
