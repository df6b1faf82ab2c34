# Post-round trust (after Muir's trust questionnaire, as used in the Bayes-POMCP user studies).
# Four 5-point Likert items; asked after every main round.
id: trust
title: "Your trust in the robot"
scale_name: "Muir trust questionnaire (adapted, 4 items)"
instructions: "Think about the robot you just played with. How much do you agree with each statement?"
items:
  - id: predictable
    type: likert
    text: "I think the robot's behavior can be predicted from moment to moment."
    points: 5
    anchors: &agree5 [Strongly disagree, Disagree, Neither agree nor disagree, Agree, Strongly agree]
  - id: dependable
    type: likert
    text: "I can count on the robot to do its job."
    points: 5
    anchors: *agree5
  - id: faith_future
    type: likert
    text: "I have faith that the robot will be able to cope with similar situations in the future."
    points: 5
    anchors: *agree5
  - id: overall
    type: likert
    text: "Overall, I trust the robot."
    points: 5
    anchors: *agree5
