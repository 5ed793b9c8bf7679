# Issue 21, input 3 (ill-posed): one block in an L corner, contact_mu 1.0, rotated 0.7 rad and
# scaled 37. The float normals make friction edges opposite up to round-off: the exact cone of
# these floats is all of R^3 (force closure), decided by the last bits. Expected: P or U, flagged.
{
 "name": "L corner",
 "units": {
  "length": "mm",
  "mass": "kg"
 },
 "gravity": 9810,
 "pusher": {
  "polygon": [
   [
    -12.65859632232988,
    -25.17498637831402
   ],
   [
    185.43553018435264,
    141.67739461624794
   ],
   [
    161.59947575655806,
    169.97655554577403
   ],
   [
    -8.195489820598373,
    26.96022897900662
   ],
   [
    -79.70365310398209,
    111.85771176758485
   ],
   [
    -108.00281403350816,
    88.02165733979028
   ]
  ]
 },
 "parts": [
  {
   "name": "a",
   "polygon": [
    [
     -8.195489820598373,
     26.96022897900662
    ],
    [
     48.402832038453774,
     74.63233783459575
    ],
    [
     24.5667776106592,
     102.93149876412183
    ],
    [
     -32.03154424839294,
     55.2593899085327
    ]
   ],
   "mass": 1.0,
   "mu_support": 0.3
  }
 ],
 "contact_mu": 1.0,
 "contacts": "auto"
}
