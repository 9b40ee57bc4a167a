"""Scenarios of the reference study: open-hole tension and orthogonal cutting."""
