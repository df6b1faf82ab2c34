# Negative Attitude Towards Robots Scale (NARS; Nomura, Suzuki, Kanda & Kato), pre-study.
# 14 items in the order of the Bayes-POMCP supplementary table, 5-point agreement scale.
# Subscales (by item id): S1 situations of interaction with robots: 04 07 08 09 10 12;
# S2 social influence of robots: 02 03 11 13 14; S3 emotions in interaction with robots:
# 01 05 06. The three S3 items are worded positively and are reverse-keyed in the published
# scale, so they carry `reverse: true` (scored 6 - answer): a higher score means a more
# negative attitude on every item. Item 09 drops a stray full stop from the paper's table.
id: nars
title: "Your attitude towards robots"
scale_name: "Negative Attitude Towards Robots Scale (NARS)"
instructions: "How much do you agree with each statement? There are no right or wrong answers."
items:
  - id: nars_01
    type: likert
    text: "I would feel relaxed talking with robots."
    points: 5
    anchors: &agree5 [Strongly disagree, Disagree, Undecided, Agree, Strongly agree]
    reverse: true
  - {id: nars_02, type: likert, points: 5, anchors: *agree5, text: "I would feel uneasy if robots really had emotions."}
  - {id: nars_03, type: likert, points: 5, anchors: *agree5, text: "Something bad might happen if robots developed into living beings."}
  - {id: nars_04, type: likert, points: 5, anchors: *agree5, text: "I would feel uneasy if I was given a job where I had to use robots."}
  - {id: nars_05, type: likert, points: 5, anchors: *agree5, reverse: true, text: "If robots had emotions, I would be able to make friends with them."}
  - {id: nars_06, type: likert, points: 5, anchors: *agree5, reverse: true, text: "I feel comfortable being with robots that have emotions."}
  - {id: nars_07, type: likert, points: 5, anchors: *agree5, text: "The word \"robot\" means nothing to me."}
  - {id: nars_08, type: likert, points: 5, anchors: *agree5, text: "I would feel nervous operating a robot in front of other people."}
  - {id: nars_09, type: likert, points: 5, anchors: *agree5, text: "I would hate the idea that robots or artificial intelligence were making judgements about things."}
  - {id: nars_10, type: likert, points: 5, anchors: *agree5, text: "I would feel very nervous just standing in front of a robot."}
  - {id: nars_11, type: likert, points: 5, anchors: *agree5, text: "I would feel that if I depend on robots too much, something bad might happen."}
  - {id: nars_12, type: likert, points: 5, anchors: *agree5, text: "I would feel paranoid talking with a robot."}
  - {id: nars_13, type: likert, points: 5, anchors: *agree5, text: "I am concerned that robots would be a bad influence on children."}
  - {id: nars_14, type: likert, points: 5, anchors: *agree5, text: "I feel that in the future, society will be dominated by robots."}
