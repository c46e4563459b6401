"""warpanim's Warp kernels (installed as ``warpanim.kernels``): plain functions of arrays."""
