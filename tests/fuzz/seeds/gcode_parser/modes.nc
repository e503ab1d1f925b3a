%
N10 G20 G91 ; relative inches
G1 X.5 Y-1.25 F10
X1
g90 g0 x0 y0 z1
G28
M30
%
