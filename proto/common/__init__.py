"""What the client and the server both use, and neither owns: absolute-deadline pacing
(``clock``), the paper's target paths (``target_paths``), latency statistics
(``statistics``) and child processes on loopback ports (``processes``).

It lives beside the wire contract because both sides already depend on that folder and
the slim client install carries it; it imports numpy and the standard library only.
"""
