"""Design, the paper's pipeline: metric, deformation, merge, fit, optimization, repair and the anchor search."""
