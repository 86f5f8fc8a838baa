"""What long commands share.

The process or Ray executor, resumable checkpoints and output directories.
"""
