"""A synchronous buck converter's output voltage in the canonical form of eq. (33) (averaged, continuous
conduction): x1 = v (V), x2 = v' (V/s), u = the duty cycle d in [0, 1].

    L i' = (Vin + dVin) d - v,   C v' = i - v / R   =>   v'' = -v / (L C) - v' / (R C) + (Vin + dVin) d / (L C)

A load-current step i_load enters as the mismatched d1 = -i_load / C (x1' = x2 + d1), a line drop either
as the parameter dVin (its nominal 0: the controller's model knows Vin only) or as a disturbance
d2 = dVin * u / (L C).  24 V to 12 V, 2 A into R = 6 ohm, L = 100 uH, C = 100 uF (1.6 kHz resonance).
"""


def f(x, t, L=100e-6, C=100e-6, R=6.0):
    return -x[0] / (L * C) - x[1] / (R * C)


def g(x, t, L=100e-6, C=100e-6, Vin=24.0, dVin=0.0):
    return (Vin + dVin) / (L * C)
