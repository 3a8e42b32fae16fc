"""warpsph: SPH fluids as NVIDIA Warp kernels, configured by YAML, exported to USD and VTK."""

__version__ = "0.1.0"
