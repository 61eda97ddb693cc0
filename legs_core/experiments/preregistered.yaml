# Preregistered parameters of the simulated human and detector behind Tables 3 and 4, the entropy
# ablation and the sensitivity sweep (issue 14). Fixed on 2026-12-15, before Table 4 was rerun
# under them. Do not change this file after seeing Table 4; if it must change, the report and the
# README say why. `HumanConfig` and `VisionConfig` carry the same values as defaults, and
# tests/test_experiments.py checks that they agree with this file.
#
# Each value: its source. "Table N" is the paper's (HRI '26, Language and Gesture-Guided Object
# Search in Partially Observable Environments); "ours" marks a choice the paper does not make.
human:
  # Table 1, cone row: mean angular error 14.4 deg, Coverage@25 0.890. A pointing error is a 2D
  # deviation of a 3D direction; an isotropic Gaussian one has a Rayleigh-distributed angle. With
  # each skeleton vector's jitter below, a Rayleigh aim of scale 11.3 deg gives the cone's axis a
  # mean error of 14.3-14.4 deg and 0.905 of errors under 25 deg (6,000 draws; 0.890 in Table 1).
  aim_sigma_deg: 11.3
  # ours: per-vector pose-estimation jitter; with the cone of Eq. 6 it gives an opening near the
  # paper's 15 deg single-vector floor (GestureConfig.sigma_min_deg).
  vector_noise_deg: 6.0
  # ours: wrist height of a standing adult pointing at the floor or a table top.
  wrist_height: 1.3
  # ours: the person stands 2 to 6 cells from what they point at (arm's reach to across a room).
  min_distance: 2
  max_distance: 6
  # ours, justified: Table 2 gives grounding accuracy per utterance type but not how often people
  # use each type; we weigh the four types equally, the least informative choice, so that the
  # language condition averages Table 2's column. Order: category only, with attribute, with a
  # spatial phrase, with both.
  utterance_mix: [0.25, 0.25, 0.25, 0.25]
  # Table 2, Set-of-Marks column: the share of utterances of each type that the grounder resolves
  # to the intended object ("none" = no spatial or attribute words).
  accuracy_none: 0.793
  accuracy_attribute: 0.944
  accuracy_spatial: 0.957
  accuracy_both: 0.818
  # ours, from issue 18's calibration target for the Set-of-Marks grounder: kappa >= 0.8 for the
  # referent, <= 0.3 for the other marks. What the words fit gets kappa_match, the rest kappa_other.
  kappa_match: 0.8
  kappa_other: 0.2
  # ours: "by the window" names the cells within 2 cells (Chebyshev) of the landmark.
  near_cells: 2
vision:
  # ours: an open-vocabulary detector prompted with the task's category fires on an object of
  # another category with 5% of its detection probability P_v.
  confusion: 0.05
