from .central_sync import CentralSync
from .seq2seq import PointerSeq2Seq

__all__ = ["CentralSync", "PointerSeq2Seq"]
