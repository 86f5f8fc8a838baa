"""What long commands share: the process/Ray executor, resumable
checkpoints and output directories.
"""
