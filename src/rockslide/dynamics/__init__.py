"""The augmented system of the body on its base (compiled kernels)."""
