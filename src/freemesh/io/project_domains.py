"""The project's own domains (``domains/`` at the repository root) and what each is for.

Paths are relative to the repository root, as the pipeline's stages run there. Training and
evolution domains are meshed to make samples; the validation domains (``val_*``) never are:
they choose the round that ships. The test domains (``test_*``) are neither sampled from nor
used to choose: with the validation domains they are the project's part of the evaluation.
"""

from __future__ import annotations

#: A2C's training domain: the paper's pentagonal plate (Fig. 23a).
TRAINING_DOMAINS = ("domains/pentagon.json",)

#: What the default profile's self-evolution meshes.
EVOLUTION_DOMAINS = tuple(
    f"domains/{name}.json"
    for name in (
        "pentagon",
        "bracket",
        "bottleneck",
        "wedge",
        "uneven",
        "plate_hole",
        "gear",
        "triangle_sharp",
        "two_holes",
        "comb",
        "blob",
        "annulus",
    )
)

#: Held-out domains: never sampled from. The first four are small; the others have the paper
#: domains' size (90-360 boundary points, many layers of elements).
VALIDATION_DOMAINS = tuple(
    f"domains/val_{name}.json"
    for name in (
        "blob",
        "kite",
        "lshape_fine",
        "trapezoid",
        "channel",
        "gear12",
        "plate_holes",
        "graded",
        "wedge_sharp",
        "strip",
        "blob_large",
        "bracket_holes",
        "cross",
        "annulus_fine",
    )
)

#: Test domains (``test_*``, issue 9): never sampled from and not used to choose the round
#: that ships, only evaluated: gear teeth, many holes, a narrow serpentine channel, graded and
#: cosine-clustered spacing, a needle wedge, long thin and curved strips, a keyhole, a star with
#: holes, a tee with a narrow stem, a notched plate with a hole.
TEST_DOMAINS = tuple(
    f"domains/test_{name}.json"
    for name in (
        "gear_fine",
        "manifold",
        "serpentine",
        "graded_l",
        "clustered_hex",
        "needle_wedge",
        "thin_strip",
        "curved_strip",
        "keyhole",
        "star_holes",
        "tee",
        "notched_plate",
    )
)

#: Where the Gmsh baselines stage meshes.
BASELINE_DOMAINS = EVOLUTION_DOMAINS[:6]
