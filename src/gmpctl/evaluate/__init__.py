"""Stage 5, `gmpctl eval`: scores an evaluable artifact against its reference with the
metric library (:mod:`gmpctl.metrics`)."""
