# yaml-language-server: $schema=../schemas/library.schema.json
# The demo instrument library, made by `errand templates generate`: each side of each
# instrument on black, its DataMatrix code's corners (TL, TR, BR, BL) and default grip
# point in template pixels, and the calibrated magnet current for picking it.
instruments:
  - id: scissors-mayo
    name: Mayo scissors, curved
    kind: scissors
    weight_g: 54
    magnet_current_a: 0.95
    sides:
      front:
        barcode: SCM01F
        image: scissors-mayo.front.png
        barcode_corners: [[138, 35], [198, 35], [198, 95], [138, 95]]
        grip: [168, 65]
      back:
        barcode: SCM01B
        image: scissors-mayo.back.png
        barcode_corners: [[138, 35], [198, 35], [198, 95], [138, 95]]
        grip: [168, 65]
  - id: scissors-mayo-straight
    name: Mayo scissors, straight
    kind: scissors
    weight_g: 55
    magnet_current_a: 0.95
    sides:
      front:
        barcode: SCS02F
        image: scissors-mayo-straight.front.png
        barcode_corners: [[138, 35], [198, 35], [198, 95], [138, 95]]
        grip: [168, 65]
      back:
        barcode: SCS02B
        image: scissors-mayo-straight.back.png
        barcode_corners: [[138, 35], [198, 35], [198, 95], [138, 95]]
        grip: [168, 65]
  - id: scissors-metzenbaum
    name: Metzenbaum scissors
    kind: scissors
    weight_g: 53
    magnet_current_a: 0.95
    sides:
      front:
        barcode: SCZ03F
        image: scissors-metzenbaum.front.png
        barcode_corners: [[134, 31], [194, 31], [194, 91], [134, 91]]
        grip: [164, 61]
      back:
        barcode: SCZ03B
        image: scissors-metzenbaum.back.png
        barcode_corners: [[134, 31], [194, 31], [194, 91], [134, 91]]
        grip: [164, 61]
  - id: scissors-iris
    name: Iris scissors
    kind: scissors
    weight_g: 43
    magnet_current_a: 0.85
    sides:
      front:
        barcode: SCI04F
        image: scissors-iris.front.png
        barcode_corners: [[128, 25], [188, 25], [188, 85], [128, 85]]
        grip: [158, 55]
      back:
        barcode: SCI04B
        image: scissors-iris.back.png
        barcode_corners: [[128, 25], [188, 25], [188, 85], [128, 85]]
        grip: [158, 55]
  - id: clamp-kelly
    name: Kelly hemostat
    kind: clamp
    weight_g: 48
    magnet_current_a: 0.9
    sides:
      front:
        barcode: CLK05F
        image: clamp-kelly.front.png
        barcode_corners: [[134, 31], [194, 31], [194, 91], [134, 91]]
        grip: [164, 61]
      back:
        barcode: CLK05B
        image: clamp-kelly.back.png
        barcode_corners: [[134, 31], [194, 31], [194, 91], [134, 91]]
        grip: [164, 61]
  - id: clamp-mosquito
    name: Mosquito hemostat
    kind: clamp
    weight_g: 42
    magnet_current_a: 0.8
    sides:
      front:
        barcode: CLM06F
        image: clamp-mosquito.front.png
        barcode_corners: [[128, 25], [188, 25], [188, 85], [128, 85]]
        grip: [158, 55]
      back:
        barcode: CLM06B
        image: clamp-mosquito.back.png
        barcode_corners: [[128, 25], [188, 25], [188, 85], [128, 85]]
        grip: [158, 55]
  - id: clamp-crile
    name: Crile hemostat
    kind: clamp
    weight_g: 46
    magnet_current_a: 0.85
    sides:
      front:
        barcode: CLC07F
        image: clamp-crile.front.png
        barcode_corners: [[132, 29], [192, 29], [192, 89], [132, 89]]
        grip: [162, 59]
      back:
        barcode: CLC07B
        image: clamp-crile.back.png
        barcode_corners: [[132, 29], [192, 29], [192, 89], [132, 89]]
        grip: [162, 59]
  - id: needle-holder-mayo-hegar
    name: Mayo-Hegar needle holder
    kind: needle_holder
    weight_g: 58
    magnet_current_a: 1
    sides:
      front:
        barcode: NHM08F
        image: needle-holder-mayo-hegar.front.png
        barcode_corners: [[138, 35], [198, 35], [198, 95], [138, 95]]
        grip: [168, 65]
      back:
        barcode: NHM08B
        image: needle-holder-mayo-hegar.back.png
        barcode_corners: [[138, 35], [198, 35], [198, 95], [138, 95]]
        grip: [168, 65]
  - id: needle-holder-crile-wood
    name: Crile-Wood needle holder
    kind: needle_holder
    weight_g: 49
    magnet_current_a: 0.9
    sides:
      front:
        barcode: NHC09F
        image: needle-holder-crile-wood.front.png
        barcode_corners: [[132, 29], [192, 29], [192, 89], [132, 89]]
        grip: [162, 59]
      back:
        barcode: NHC09B
        image: needle-holder-crile-wood.back.png
        barcode_corners: [[132, 29], [192, 29], [192, 89], [132, 89]]
        grip: [162, 59]
  - id: forceps-adson
    name: Adson tissue forceps
    kind: forceps
    weight_g: 40
    magnet_current_a: 0.8
    sides:
      front:
        barcode: FAD10F
        image: forceps-adson.front.png
        barcode_corners: [[101, 15], [161, 15], [161, 75], [101, 75]]
        grip: [131.4, 45]
      back:
        barcode: FAD10B
        image: forceps-adson.back.png
        barcode_corners: [[101, 15], [161, 15], [161, 75], [101, 75]]
        grip: [131.4, 45]
  - id: forceps-debakey
    name: DeBakey atraumatic forceps
    kind: forceps
    weight_g: 46
    magnet_current_a: 0.85
    sides:
      front:
        barcode: FDB11F
        image: forceps-debakey.front.png
        barcode_corners: [[143, 15], [203, 15], [203, 75], [143, 75]]
        grip: [173.2, 45]
      back:
        barcode: FDB11B
        image: forceps-debakey.back.png
        barcode_corners: [[143, 15], [203, 15], [203, 75], [143, 75]]
        grip: [173.2, 45]
  - id: forceps-dressing
    name: Dressing forceps
    kind: forceps
    weight_g: 43
    magnet_current_a: 0.85
    sides:
      front:
        barcode: FDR12F
        image: forceps-dressing.front.png
        barcode_corners: [[120, 15], [180, 15], [180, 75], [120, 75]]
        grip: [150.4, 45]
      back:
        barcode: FDR12B
        image: forceps-dressing.back.png
        barcode_corners: [[120, 15], [180, 15], [180, 75], [120, 75]]
        grip: [150.4, 45]
  - id: scalpel-handle-3
    name: Scalpel handle no. 3, with blade
    kind: scalpel
    weight_g: 38
    magnet_current_a: 0.8
    sides:
      front:
        barcode: SH313F
        image: scalpel-handle-3.front.png
        barcode_corners: [[115, 15], [175, 15], [175, 75], [115, 75]]
        grip: [144.6, 45]
      back:
        barcode: SH313B
        image: scalpel-handle-3.back.png
        barcode_corners: [[115, 15], [175, 15], [175, 75], [115, 75]]
        grip: [144.6, 45]
  - id: scalpel-handle-4
    name: Scalpel handle no. 4, with blade
    kind: scalpel
    weight_g: 43
    magnet_current_a: 0.85
    sides:
      front:
        barcode: SH414F
        image: scalpel-handle-4.front.png
        barcode_corners: [[127, 15], [187, 15], [187, 75], [127, 75]]
        grip: [157.2, 45]
      back:
        barcode: SH414B
        image: scalpel-handle-4.back.png
        barcode_corners: [[127, 15], [187, 15], [187, 75], [127, 75]]
        grip: [157.2, 45]
  - id: retractor-senn
    name: Senn retractor
    kind: retractor
    weight_g: 54
    magnet_current_a: 0.95
    sides:
      front:
        barcode: RSN15F
        image: retractor-senn.front.png
        barcode_corners: [[176, 25], [236, 25], [236, 85], [176, 85]]
        grip: [206, 55]
      back:
        barcode: RSN15B
        image: retractor-senn.back.png
        barcode_corners: [[176, 25], [236, 25], [236, 85], [176, 85]]
        grip: [206, 55]
  - id: retractor-army-navy
    name: Army-Navy retractor
    kind: retractor
    weight_g: 59
    magnet_current_a: 1
    sides:
      front:
        barcode: RAN16F
        image: retractor-army-navy.front.png
        barcode_corners: [[196, 25], [256, 25], [256, 85], [196, 85]]
        grip: [226, 55]
      back:
        barcode: RAN16B
        image: retractor-army-navy.back.png
        barcode_corners: [[196, 25], [256, 25], [256, 85], [196, 85]]
        grip: [226, 55]
