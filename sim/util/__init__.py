"""What every layer above uses: atomic writes, the compiled-loop cache, input
validation, limits, statistics and plotting.
"""
