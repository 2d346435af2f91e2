"""All queries, one module per aggregate. Functions take a Session first, flush when the
caller needs ids, and never commit: the request or task that owns the session does.
"""
