"""The EHA sensor-set table of docs/sensing.md ("Sensor sets"): DOBTSMC in the deployed (discrete) mode.

Runs every row of :data:`dobtsmc.report.sensor_table.DEFAULT_ROWS` (or ``--rows FILE``) over
noise seeds 0-9 on the project's process pool and prints the markdown table::

    python benchmarks/sensor_table.py --workers 2
    python benchmarks/sensor_table.py --plants 20 --workers 2   # 20 random +-5 % plants x the noise seeds

See :mod:`dobtsmc.report.sensor_table` for what a row is and what a cell means.
"""

import sys

from dobtsmc.report.sensor_table import main

if __name__ == "__main__":  # the pool's workers import this file: the guard keeps them from running it
    sys.exit(main())
