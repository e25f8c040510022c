"""Gait metrics of a legged robot on plain numpy arrays (definitions: ``docs/metrics.md``).

No file I/O, no plotting, no mujoco import: the analysis layer extracts the arrays from a log
and passes them in. Conventions used throughout:

- A per-leg array has its legs on the last axis, shape ``(n, legs)``, in the order of the
  ``legs`` names given to :func:`analyse_gait` (default the hexapod's
  ``LEGS = ("L1", "L2", "L3", "R1", "R2", "R3")``). Relative phases are taken against the
  first leg. The tripod metrics (R_tri, TCS, per-sample gait classes) exist only for the
  hexapod's six legs in ``LEGS`` order: tripod A = {L1, R2, L3}, tripod B = {R1, L2, R3}.
- Gait templates are per leg count (``TEMPLATE_SETS``), with the legs in the set's role
  order: the hexapod's ``LEGS``; a quadruped's ``QUADRUPED_LEGS = ("LF", "RF", "LH", "RH")``
  (left fore, right fore, left hind, right hind). Other leg counts have no templates.
- ``time_s`` is the sample time [s], shape ``(n,)``, strictly increasing and (nearly)
  uniformly sampled.
- Stance is ``True`` while the foot carries load; swing is ``~stance``. A touchdown is the
  first stance sample after swing, a lift-off the first swing sample after stance. A swing is
  the time interval ``[t(lift-off), t(touchdown))``.
- Leg phase theta [rad] is 0 at touchdown and grows by 2 pi per stride (event phase).
- Relative phase between legs: ``phi_ij = wrap(theta_j - theta_i)``, i.e. the phase *lead*
  of leg j over leg i; it is reported in degrees in ``[0, 360)``, like the template offsets
  (cycles x 360). With this convention the wave template ``0, 1/6, ..., 5/6`` is a
  back-to-front metachronal wave (L3 steps before L2 before L1).
- The single-pair helper :func:`relative_phase` instead reports the *lag* of b behind a in
  ``(-180, 180]`` (positive = b lags a), as used for antagonist pairs.
- Undefined quantities are NaN in arrays and ``None`` in the metrics dict, which is plain
  JSON (``json.dumps(metrics, allow_nan=False)`` succeeds).

The package, a module per concept (each imports only those before it):

- :mod:`~musclerun.gait.signals`: input checks, angles, circular statistics;
- :mod:`~musclerun.gait.legs`: leg names, tripods, gait templates per leg count;
- :mod:`~musclerun.gait.settings`: :class:`GaitSettings`, every default once;
- :mod:`~musclerun.gait.jsonable`: metrics as plain JSON;
- :mod:`~musclerun.gait.stance`: stance from contacts, the legs' motion or the lift angle;
- :mod:`~musclerun.gait.phases`: events, event and analytic phase, relative phases;
- :mod:`~musclerun.gait.strides`: strides, swings, oscillation amplitude and frequency;
- :mod:`~musclerun.gait.tripod`: R_tri, the per-sample gait classes, TCS (hexapod);
- :mod:`~musclerun.gait.classify`: template distances, coordination, the gait label;
- :mod:`~musclerun.gait.motion`: heading, body motion, muscle work, cost of transport;
- :mod:`~musclerun.gait.analyse`: :func:`analyse_gait`, the stages in order.
"""

from musclerun.gait.analyse import (
    TRIPOD_METRIC_KEYS,
    GaitAnalysis,
    GaitReliabilityWarning,
    analyse_gait,
)
from musclerun.gait.classify import (
    UNCLASSIFIED,
    Coordination,
    coordination,
    label_max_distance,
    mirror_offsets,
    nearest_template,
    nearest_template_name,
    template_distance,
    template_separation,
)
from musclerun.gait.jsonable import (
    round_floats,
    to_jsonable,
)
from musclerun.gait.legs import (
    HEXAPOD_TEMPLATE_SET,
    LEGS,
    N_LEGS,
    QUADRUPED_LEGS,
    QUADRUPED_TEMPLATE_SET,
    QUADRUPED_TEMPLATES,
    TEMPLATE_SETS,
    TEMPLATES,
    TETRAPOD_PAIRS,
    TRIPOD_A,
    TRIPOD_B,
    TemplateSet,
)
from musclerun.gait.motion import (
    body_motion,
    cost_of_transport,
    heading_rad,
    muscle_positive_work,
)
from musclerun.gait.phases import (
    Band,
    PhaseRelation,
    analytic_phase,
    event_phase,
    events,
    relative_phase,
    relative_phase_matrix,
)
from musclerun.gait.settings import (
    GRAVITY_M_PER_S2,
    GaitSettings,
)
from musclerun.gait.signals import (
    TWO_PI,
    BoolArray,
    ComplexArray,
    FloatArray,
    IntArray,
    wrap,
)
from musclerun.gait.stance import (
    contact_stance,
    debounce,
    lift_thresholds,
    motion_stance,
    stance_from_contacts,
    stance_from_lift,
    swing_gaps,
)
from musclerun.gait.strides import (
    LegStrides,
    Oscillation,
    leg_strides,
    oscillation,
    protraction_frequency,
    swings,
)
from musclerun.gait.tripod import (
    GAIT_CLASSES,
    TcsResult,
    TripodOrder,
    gait_class_fractions,
    r_tri_series,
    tripod_coordination_strength,
    tripod_order,
)

__all__ = [
    "analyse_gait",
    "analytic_phase",
    "Band",
    "body_motion",
    "BoolArray",
    "ComplexArray",
    "contact_stance",
    "Coordination",
    "coordination",
    "cost_of_transport",
    "debounce",
    "event_phase",
    "events",
    "FloatArray",
    "gait_class_fractions",
    "GAIT_CLASSES",
    "GaitAnalysis",
    "GaitReliabilityWarning",
    "GaitSettings",
    "GRAVITY_M_PER_S2",
    "heading_rad",
    "HEXAPOD_TEMPLATE_SET",
    "IntArray",
    "label_max_distance",
    "leg_strides",
    "LEGS",
    "LegStrides",
    "lift_thresholds",
    "mirror_offsets",
    "motion_stance",
    "muscle_positive_work",
    "N_LEGS",
    "nearest_template",
    "nearest_template_name",
    "oscillation",
    "Oscillation",
    "PhaseRelation",
    "protraction_frequency",
    "QUADRUPED_LEGS",
    "QUADRUPED_TEMPLATE_SET",
    "QUADRUPED_TEMPLATES",
    "r_tri_series",
    "relative_phase",
    "relative_phase_matrix",
    "round_floats",
    "stance_from_contacts",
    "stance_from_lift",
    "swing_gaps",
    "swings",
    "TcsResult",
    "template_distance",
    "template_separation",
    "TEMPLATE_SETS",
    "TEMPLATES",
    "TemplateSet",
    "TETRAPOD_PAIRS",
    "to_jsonable",
    "TRIPOD_A",
    "TRIPOD_B",
    "tripod_coordination_strength",
    "TRIPOD_METRIC_KEYS",
    "tripod_order",
    "TripodOrder",
    "TWO_PI",
    "UNCLASSIFIED",
    "wrap",
]
