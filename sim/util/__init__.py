"""What every layer above uses.

Atomic writes, the compiled-loop cache, input validation, limits, statistics and plotting.
"""
