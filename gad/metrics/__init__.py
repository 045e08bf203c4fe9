"""Measures of a policy beyond the paper's: the discriminator-free style metric."""
