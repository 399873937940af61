"""Pictures: primitives with their demonstrations, and run logs (deterministic PNGs).

Notation (as in the papers): mu_i = [tmu_i; smu_i] and Sigma_i = [[ttS, tsS], [stS, ssS]] are
state i's Gaussian over [t; s]; the ellipses are its 2-sigma contours; delta(t) is the tube
radius ([Lee2011] eq. 4) drawn as the band mean +- delta; w are TTC's barycentric weights.
matplotlib is imported inside the functions that draw (Agg canvas, no pyplot).
"""

from kinteach.plot.primitive import plot_primitive
from kinteach.plot.run import plot_run

__all__ = ["plot_primitive", "plot_run"]
