"""Run a pymavlink/MAVProxy console script with our generated dialect importable.

    python with_dialect.py DIALECT_DIR SCRIPT [ARGS...]

pymavlink loads a dialect as the module pymavlink.dialects.v20.<name>; the generated
mavftc.py lives in a temporary folder, so append that folder to the package's __path__
and then run SCRIPT as __main__ (MAVLINK20=1 must be in the environment).
"""

import os
import runpy
import sys

if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    os.environ.setdefault("MAVLINK20", "1")
    import pymavlink.dialects.v20 as v20

    v20.__path__.append(sys.argv[1])
    target = sys.argv[2]
    sys.argv = [target] + sys.argv[3:]
    runpy.run_path(target, run_name="__main__")
