"""warpanim's Warp kernels (installed as ``warpanim.kernels``): plain functions of arrays.

Nothing here is differentiated, so every module is compiled without Warp's adjoint (backward)
code: ``wp.set_module_options({"enable_backward": False})`` after the imports of each. With the
adjoints the fused step kernel took 33 s to compile for the CPU and more than 250 s for an H100
(NVRTC); see benchmarks/RESULTS.md, "compile".
"""
