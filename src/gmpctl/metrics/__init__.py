"""The metric library: the paper's naturalness and tracking metrics on motion, below
every stage (it imports core only)."""
