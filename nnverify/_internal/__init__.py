"""Private helpers of nnverify modules; not public API."""
