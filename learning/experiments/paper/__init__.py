"""The paper's report.

``territory reproduce``, its claims, and the results beyond the paper.
"""
