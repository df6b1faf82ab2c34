# Pre-study demographics: age, gender, highest completed education, prior robot experience.
id: demographics
title: "About you"
instructions: "These questions help us describe who took part. Answers are stored without your name."
items:
  - id: age
    type: number
    text: "How old are you (in years)?"
    min: 18
    max: 100
    integer: true
  - id: gender
    type: single_choice
    text: "What is your gender?"
    options:
      - {value: woman, label: Woman}
      - {value: man, label: Man}
      - {value: non_binary, label: Non-binary}
      - {value: self_describe, label: "Prefer to self-describe"}
      - {value: prefer_not_to_say, label: "Prefer not to say"}
  - id: gender_self_description
    type: text
    text: "If you chose to self-describe, how do you describe your gender?"
    required: false
    max_length: 100
  - id: education
    type: single_choice
    text: "What is the highest level of education you have completed?"
    options:
      - {value: below_secondary, label: "Less than secondary (high) school"}
      - {value: secondary, label: "Secondary (high) school"}
      - {value: some_college, label: "Some college or vocational training, no degree"}
      - {value: bachelor, label: "Bachelor's degree"}
      - {value: master, label: "Master's degree"}
      - {value: doctorate, label: "Doctorate (PhD or equivalent)"}
      - {value: prefer_not_to_say, label: "Prefer not to say"}
  - id: robot_experience
    type: likert
    text: "How much experience have you had working or playing with robots (including robot games and simulations)?"
    points: 5
    anchors: [None at all, A little, Some, Quite a lot, A great deal]
