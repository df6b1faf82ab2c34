# Willingness to comply with (or change one's decision after) the robot's interventions,
# adapted from a feedback survey on human-human interaction. Four 5-point Likert items.
id: willingness
title: "Your response to the robot's interventions"
scale_name: "Willingness to comply (adapted from Raemdonck & Strijbos, 2013)"
instructions: "Think about the times the robot stepped in during the round you just played. How much do you agree with each statement?"
items:
  - id: improve_decision
    type: likert
    text: "I would be willing to improve my decision after the robot's intervention."
    points: 5
    anchors: &agree5 [Strongly disagree, Disagree, Neither agree nor disagree, Agree, Strongly agree]
  - id: invest_effort
    type: likert
    text: "I would be willing to invest a lot of effort in making another decision."
    points: 5
    anchors: *agree5
  - id: do_better
    type: likert
    text: "The robot's intervention makes me willing to do a better job of making better decisions."
    points: 5
    anchors: *agree5
  - id: suggestions
    type: likert
    text: "The robot's intervention provides suggestions as to how I could make better decisions."
    points: 5
    anchors: *agree5
