# yaml-language-server: $schema=../schemas/scenario.schema.json
# The dirty side: debris smudges one code in five past reading. Those instruments stay in the
# tray for the nurse; everything else is sorted.
scenario: dirty_tray
faults: { smudge: 0.2 }
