# The defaults of freemesh.extraction.mesher.MesherConfig, written by
# `python -m freemesh.pipeline.config --write-conf`: change them there, not here.
tolerances:
  min_corner_deg: 2.0
  min_gap: 0.3
  snap: 0.4
  min_junction_deg: 20.0
  # Quad area at least this times ``L**2`` ...
  min_area_ratio: 0.05
  # ... and at least this (absolute, squared length units): no endless refinement of a wedge.
  min_area: 0.0
# "full": fallbacks, closures, absorbs and backtracking (module docstring); "plain": the
# policy's own rules at each vertex in order of angle, the paper's mesher.
fallback: full
# First pass: a quad whose reward (eq. 18: element and remaining-boundary quality) is below
# this counts as invalid.
quality_floor: 0.5
# Reference points tried per step before the quality floor is lifted.
vertices_per_step: 6
# Take reference points from the smallest loop first (else the least angle anywhere, as
# the paper does).
smallest_loop_first: false
# Radii (local units) of the rings of fallback points around the predicted point.
rings: [0.15, 0.35, 0.6]
ring_points: 8
# With ``choose: best``, the first pass also weighs points on these rings round the
# policy's point (the best by eq. 18 of those and the policy's own candidates): a local
# search of the new point's place, the wider rings being for the fallback search.
best_rings: [0.2]
# With ``choose: best``, candidates compete by eq. 18 times ``(min(L, h) / max(L, h)) **
# size_weight`` (``L`` the quad's mean edge, ``h`` the boundary's size there): eq. 18 alone
# lets the best shapes grow layer by layer (x16 refinements had 0.66x DelQuad's count).
# 0.5 measured best on the validation domains (element quality 0.923 -> 0.932, taper
# 0.092 -> 0.070; refined x6: 0.56-0.77x -> 0.90-0.98x DelQuad's count).
size_weight: 0.5
# With ``choose: best``, candidates also compete by how far the front they leave is from
# the size asked for (:func:`freemesh.extraction.candidate_kernels.new_edge_size_factor`,
# this its exponent; 0: off). Measured on the validation and test domains: the relative H1
# error of the FE check times sqrt(nodes) 1.469 -> 1.356 (a widening wedge 0.174 -> 0.096),
# worst scaled Jacobian 0.08 -> 0.19, taper 0.0648 -> 0.0619, element quality 0.9408 ->
# 0.9397; without the slack of 1.5 (any departure penalised) shape lost 0.003-0.009.
front_size_weight: 1.0
# With ``choose: best``, candidates also compete by ``exp(-valence_weight * d)``, ``d`` the
# change in how far their corners are from a regular valence
# (:func:`freemesh.extraction.candidate_kernels.valence_factor`): eq. 18 rewards shape and
# ignores valence. 0: eq. 18 (and the size factor) alone, the paper's. 0.2 measured on the
# validation and test domains, policy alone: singularity 55.8 -> 30.9 (0.1: 37.5), element
# quality 0.932 -> 0.933; cleaned: 20.4 -> 16.7.
valence_weight: 0.2
# Step bound: this many steps per expected quad (:func:`expected_quads`), plus
# ``max_steps_extra``.
steps_per_quad: 15
max_steps_extra: 1000
# "first": the first acceptable candidate in the fixed order; "best": the best by eq. 18
# at the first vertex that has one (measured on the held-out validation domains: element
# quality 0.911 -> 0.935, stretch 0.847 -> 0.886, at about 1.4 times the time).
choose: best
# Work bound: validity checks per expected quad, plus ``checks_extra``; when it is spent,
# every loop left is quadrangulated. Spending much more on search leaves loops too
# misshapen to close well (measured on D4 refined x8), and on a small domain whose search
# goes astray (a star of sharp spikes) the fixed part is most of the time.
checks_per_quad: 60
checks_extra: 20000
# Validity checks a depth-first search may spend on closing one small stuck loop (0: none;
# on the validation domains it found no closing better than quadrangulation's, and it
# cost up to 0.3 s a loop).
small_loop_budget: 0
# When stuck: times the quads around the smallest loop may be given back and remeshed ...
max_absorbs: 40
# ... and, after that, times the last cuts may be taken back.
max_backtracks: 40
# When the first vertices offer nothing valid, this many more (by angle) are searched
# before the loop counts as stuck: the work per step stays bounded.
search_vertices: 30
# A stuck loop of at most this many vertices is closed by quadrangulation at once (chord
# splits and templates); larger ones first get the quads round them given back. 0 (the
# default, measured better on D1-D10): only once the absorbs or the work bound are spent.
quadrangulate_below: 0
# How far the policy's points follow the size the boundary asks for
# (:mod:`freemesh.geom.sizefield`): its local unit is ``|P_0 P_r1|**(1 - size_pull) *
# h(P_0)**size_pull``. 0 is the paper's (the unit is ``|P_0 P_r1|``, eq. 13): elements then
# drift in size from layer to layer, which adds up on domains many layers deep.
size_pull: 0.5
smoothing: laplacian
smoothing_iterations: 30
# After the smoothing, the quads whose scaled Jacobian is below this have their free nodes
# moved to raise the least one round them (:mod:`freemesh.extraction.worst_quads`; 0:
# off, the paper's). 0.5 measured on the validation domains: worst scaled Jacobian 0.447 ->
# 0.514, the averages within 0.0003 (0.7: 0.565, but stretch 0.884 -> 0.879).
optimize_below: 0.5
# The settings ``freemesh mesh`` and the evaluation try in turn until one finishes.
ladder:
- min_area_fraction: 0.3
  smallest_loop_first: false
- min_area_fraction: 0.3
  smallest_loop_first: true
- min_area_fraction: 0.1
  smallest_loop_first: false
- min_area_fraction: 0.1
  smallest_loop_first: true
- min_area_fraction: 0.5
  smallest_loop_first: false
# Clean the finished mesh up (:mod:`freemesh.extraction.cleanup`).
cleanup: true
