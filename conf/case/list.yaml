# A hand-picked list of samples (ids or DLC names): `case=list case.samples=[S1,S6,DLC8]`.
name: list
samples: [S1, S6, S13, S26]
