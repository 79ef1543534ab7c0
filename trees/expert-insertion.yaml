name: expert-insertion
description: >
  The expert baseline for prismatic pegs in a hole perturbed in position and yaw: approach and
  contact (the shared subtree), then corner-first tilted insertion (corner_insert). The peg is
  lifted, shifted 3.5 mm towards the hole centre and tilted 0.16 rad about a face diagonal so that
  one corner of its bottom face lies over the hole whatever the perturbation; pushed down, that
  corner drops into the hole, and a lateral push (5 N along +x and +y, laterally compliant) slides
  it into the hole's corner, which registers x and y. The peg is then stood up about that corner
  with zero rotational stiffness about the hole axis, so the two walls turn its yaw into the
  hole's, and pushed in with a small oscillating yaw torque that frees a peg resting on the lip
  with a residual yaw error; once 2 mm deep a weak yaw spring (1 Nm/rad) keeps a round peg from
  spinning out of the yaw tolerance.
root:
  sequence:
    - subtree: approach-contact.yaml
    - action:
        primitive: corner_insert
        params:
          depth_m: 0.02
          corner_m: [0.0175, 0.0125]
          offset_m: 0.0035
          tilt_rad: 0.16
          push_n: 10
          slide_push_n: 5
          corner_force_n: 5
          slide_stiffness: [0, 0, 0, 100, 100, 0]
          yaw_torque_nm: 0.05
          yaw_frequency_hz: 1.0
          engage_depth_m: 0.002
          engaged_yaw_stiffness: 1.0
