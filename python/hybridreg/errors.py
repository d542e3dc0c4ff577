"""Warning classes; input errors are plain ValueError."""


class HybridregWarning(UserWarning):
    """Something the user must know about an answer that was still returned."""


class GaugeWarning(HybridregWarning):
    """Some parameters are not determined by the data; a rule fixed them."""
