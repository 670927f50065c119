# # Template of e camer¿¿Ã@@@@@ues. t@@@	@@@@@@@@@@@@@@À¿¿Ãera
comment: "left%thešal camera"

# T˜šß’š¡c'cameras pose in the body fé_BSram, useam1's TTeTe
...  
- BS then holds th.- 	0, ÿ400.0,