"""Walk generation (report Section III): parameters, similarity, keyframes, heuristics, IK."""

from zoomorph.gait.api import frame_times, walk, walk_batch, walk_params, walk_params_batch
from zoomorph.gait.generator import WalkGenerator
from zoomorph.gait.params import FEET, WalkParams, field_specs
from zoomorph.gait.references import choose_reference, choose_references, load_walk, reference_names, reference_walk, save_walk
from zoomorph.gait.similarity import at_speed, transfer
from zoomorph.motion import Motion

__all__ = ["FEET", "Motion", "frame_times", "WalkGenerator", "WalkParams", "at_speed", "choose_reference", "choose_references",
           "field_specs",
           "load_walk", "reference_names", "reference_walk", "save_walk", "transfer", "walk", "walk_batch",
           "walk_params", "walk_params_batch"]
