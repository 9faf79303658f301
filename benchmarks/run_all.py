"""Run every benchmark (triangulation vs Delaunay, EMST vs mlpack / Delaunay+MST, planar vs Delaunay / Triangle,
the nonobtuse cluster shortcut vs ring-by-ring separation)."""
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
for script in ["bench_triangulate.py", "bench_emst.py", "bench_planar.py", "bench_check.py"]:
    print(f"== {script}", flush=True)
    subprocess.run([sys.executable, os.path.join(HERE, script)] + sys.argv[1:], check=True)
print("== bench_clusters.py", flush=True)
subprocess.run([sys.executable, os.path.join(HERE, "bench_clusters.py")] + (["--quick"] if "--quick" in sys.argv else []),
               check=True)
