"""Motion layer: PlaCo IK, TOPP-RA timing, limit checks, reachability masks."""
