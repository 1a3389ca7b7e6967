from .elite import EliteEpisodeBuffer, rank_values

__all__ = ["EliteEpisodeBuffer", "rank_values"]
