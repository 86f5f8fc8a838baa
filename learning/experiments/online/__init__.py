"""Online sessions.

Their configuration, the session loop with exact resume, its outputs, replicate sessions.
"""
