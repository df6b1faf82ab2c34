# Robot likeability (the Godspeed likeability scale): five 5-point semantic differentials.
# The negative pole is on the left for every pair, so no item is reverse-keyed.
id: likeability
title: "Your impression of the robot"
scale_name: "Godspeed questionnaire: likeability"
instructions: "Rate your impression of the robot you just played with on each scale."
items:
  - {id: like, type: semantic_differential, text: "Dislike – Like", points: 5, left: Dislike, right: Like}
  - {id: friendly, type: semantic_differential, text: "Unfriendly – Friendly", points: 5, left: Unfriendly, right: Friendly}
  - {id: kind, type: semantic_differential, text: "Unkind – Kind", points: 5, left: Unkind, right: Kind}
  - {id: pleasant, type: semantic_differential, text: "Unpleasant – Pleasant", points: 5, left: Unpleasant, right: Pleasant}
  - {id: nice, type: semantic_differential, text: "Awful – Nice", points: 5, left: Awful, right: Nice}
