"""The Rerun side: a shared-memory frame ring the loop writes and a separate logger process
that turns frames into Rerun entities. Imports nothing of the loop."""
