"""Online sessions: their configuration, the session loop with
exact resume, its outputs, and replicate sessions.
"""
