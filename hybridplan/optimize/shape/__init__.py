"""Shape freedom: the jerk-step family's NLP and the front it adds to the paper family's."""
