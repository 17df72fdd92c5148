"""Floor 1: town conversion, the semantic map, rasterisation and pictures."""

from rcr_sumo.maps.semantic_map import Label, SemanticMap

__all__ = ["Label", "SemanticMap"]
