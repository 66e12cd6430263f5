"""scikit-image's equalize_adapthist (CLAHE) on the benchmark volume, timed.

Run with Debian's python3 (python3-skimage). Prints JSON.
usage: skimage_clahe.py VOLUME.raw N
"""
import json
import sys
import time

import numpy as np
from skimage import exposure

path, n = sys.argv[1], int(sys.argv[2])
volume = np.fromfile(path, dtype=np.float32).reshape(n, n, n)
volume = (volume - volume.min()) / (volume.max() - volume.min())
t0 = time.perf_counter()
exposure.equalize_adapthist(volume, kernel_size=n // 8)
print(json.dumps({"clahe_seconds": time.perf_counter() - t0}))
