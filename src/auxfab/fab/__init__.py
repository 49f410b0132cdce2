"""Fabrication in millimetres: solids (the manifold3d adapter), joints, parts, plates, coupons, guides and exporters."""
