"""Settings of the render-throughput benchmark: sizes, the orbit's elevation and the
paper's figures (Carrard & Juliachs 2006, Tables 2-4)."""

SIZES = (256, 512, 768, 1024)
VTK_SIZES = (256, 512)
ELEVATION = 20.0
PAPER_BYTES_PER_TET = 64
PAPER = {  # Carrard & Juliachs 2006, Xeon 3 GHz + GeForce 6800 GT (AGP 8x), 1.25M tets
    "device": "Intel Xeon 3.0 GHz + NVIDIA GeForce 6800 GT (NV40, AGP 8x), 2006",
    "table2": {256: {"t_sorting": 0.33, "t_rendering": 0.36, "t_frame": 0.70, "tets_per_s": 1.78e6},
               512: {"t_sorting": 0.33, "t_rendering": 0.86, "t_frame": 1.21, "tets_per_s": 1.03e6},
               768: {"t_sorting": 0.33, "t_rendering": 1.74, "t_frame": 2.09, "tets_per_s": 0.60e6},
               1024: {"t_sorting": 0.33, "t_rendering": 2.92, "t_frame": 3.29, "tets_per_s": 0.38e6}},
    "table3": {256: {"t_rendering": 0.20, "tets_per_s": 6.27e6, "ratio": 1.8},
               512: {"t_rendering": 0.20, "tets_per_s": 6.31e6, "ratio": 4.3},
               768: {"t_rendering": 0.20, "tets_per_s": 6.14e6, "ratio": 8.7},
               1024: {"t_rendering": 0.27, "tets_per_s": 4.64e6, "ratio": 10.8}},
    "table4": {256: {"t_rendering": 0.20, "t_frame": 0.20, "MB_per_s": 405},
               512: {"t_rendering": 0.20, "t_frame": 0.20, "MB_per_s": 398},
               768: {"t_rendering": 0.19, "t_frame": 0.20, "MB_per_s": 408},
               1024: {"t_rendering": 0.20, "t_frame": 0.20, "MB_per_s": 399}},
}
TARGET_RATIO = 3.0
#: The footprint whose ratio to VTK the scenes' target reads (the renderer's default).
FOOTPRINT = "auto"
