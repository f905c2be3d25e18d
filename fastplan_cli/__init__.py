"""fastplan: motion planning for the feed support system of FAST (Yao et al. 2020)."""

__version__ = "0.1.0"
