"""dobtsmc."""
