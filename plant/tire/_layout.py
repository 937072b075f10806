"""Layout of the tire parameter vector ``p`` passed to the compiled tire kernels.

One vector for every Magic Formula version. Indices 0..144 are the MF 5.2 / PAC2002
coefficients, generated once and then kept by hand; the MF-Tyre 6.1 / 6.2 additions (pressure
terms, camber-stiffness scalings, structural stiffnesses) are appended after them, so the MF 5.2
indices, and every kernel of :mod:`plant.tire.mf52`, are unchanged. ``p[FITTYP]`` is the version
field (6 / 21: MF 5.2, 61 / 62: MF 6.1 / 6.2) that :func:`plant.tire.tire_forces` dispatches on;
``p[ALPHA_STAR]`` switches MFeval's alpha-star definition on (MF 6.x only).

Every kernel reads ``p[PKY1]`` etc. with the plain ``int`` constants below (numba folds
module-level ints into the compiled code). :class:`TireIndex` is the same layout as an
``IntEnum`` for documentation and for Python callers; ``tests/plant/test_tire.py`` checks that
the two agree and that :meth:`plant.tire.TireParameters.as_array` fills the vector in this order.

The names are the ``.tir`` keys (``ALPHA_STAR`` is an evaluation option, not a key).
``SECTIONS`` maps each to the ADAMS section it is written in.
"""

from __future__ import annotations

from enum import IntEnum
from types import MappingProxyType
from typing import Final

# --- plain int constants: use these inside kernels ---------------------------------------
# [MODEL]
LONGVL: Final = 0
VXLOW: Final = 1
# [DIMENSION]
UNLOADED_RADIUS: Final = 2
WIDTH: Final = 3
ASPECT_RATIO: Final = 4
RIM_RADIUS: Final = 5
RIM_WIDTH: Final = 6
# [VERTICAL]
FNOMIN: Final = 7
VERTICAL_STIFFNESS: Final = 8
VERTICAL_DAMPING: Final = 9
BREFF: Final = 10
DREFF: Final = 11
FREFF: Final = 12
# [LONG_SLIP_RANGE]
KPUMIN: Final = 13
KPUMAX: Final = 14
# [SLIP_ANGLE_RANGE]
ALPMIN: Final = 15
ALPMAX: Final = 16
# [INCLINATION_ANGLE_RANGE]
CAMMIN: Final = 17
CAMMAX: Final = 18
# [VERTICAL_FORCE_RANGE]
FZMIN: Final = 19
FZMAX: Final = 20
# [SCALING_COEFFICIENTS]
LFZO: Final = 21
LCX: Final = 22
LMUX: Final = 23
LEX: Final = 24
LKX: Final = 25
LHX: Final = 26
LVX: Final = 27
LGAX: Final = 28
LCY: Final = 29
LMUY: Final = 30
LEY: Final = 31
LKY: Final = 32
LHY: Final = 33
LVY: Final = 34
LGAY: Final = 35
LTR: Final = 36
LRES: Final = 37
LGAZ: Final = 38
LXAL: Final = 39
LYKA: Final = 40
LVYKA: Final = 41
LS: Final = 42
LSGKP: Final = 43
LSGAL: Final = 44
LGYR: Final = 45
LMX: Final = 46
LVMX: Final = 47
LMY: Final = 48
# [LONGITUDINAL_COEFFICIENTS]
PCX1: Final = 49
PDX1: Final = 50
PDX2: Final = 51
PDX3: Final = 52
PEX1: Final = 53
PEX2: Final = 54
PEX3: Final = 55
PEX4: Final = 56
PKX1: Final = 57
PKX2: Final = 58
PKX3: Final = 59
PHX1: Final = 60
PHX2: Final = 61
PVX1: Final = 62
PVX2: Final = 63
RBX1: Final = 64
RBX2: Final = 65
RCX1: Final = 66
REX1: Final = 67
REX2: Final = 68
RHX1: Final = 69
PTX1: Final = 70
PTX2: Final = 71
PTX3: Final = 72
# [OVERTURNING_COEFFICIENTS]
QSX1: Final = 73
QSX2: Final = 74
QSX3: Final = 75
# [LATERAL_COEFFICIENTS]
PCY1: Final = 76
PDY1: Final = 77
PDY2: Final = 78
PDY3: Final = 79
PEY1: Final = 80
PEY2: Final = 81
PEY3: Final = 82
PEY4: Final = 83
PKY1: Final = 84
PKY2: Final = 85
PKY3: Final = 86
PHY1: Final = 87
PHY2: Final = 88
PHY3: Final = 89
PVY1: Final = 90
PVY2: Final = 91
PVY3: Final = 92
PVY4: Final = 93
RBY1: Final = 94
RBY2: Final = 95
RBY3: Final = 96
RCY1: Final = 97
REY1: Final = 98
REY2: Final = 99
RHY1: Final = 100
RHY2: Final = 101
RVY1: Final = 102
RVY2: Final = 103
RVY3: Final = 104
RVY4: Final = 105
RVY5: Final = 106
RVY6: Final = 107
PTY1: Final = 108
PTY2: Final = 109
# [ROLLING_COEFFICIENTS]
QSY1: Final = 110
QSY2: Final = 111
QSY3: Final = 112
QSY4: Final = 113
# [ALIGNING_COEFFICIENTS]
QBZ1: Final = 114
QBZ2: Final = 115
QBZ3: Final = 116
QBZ4: Final = 117
QBZ5: Final = 118
QBZ9: Final = 119
QBZ10: Final = 120
QCZ1: Final = 121
QDZ1: Final = 122
QDZ2: Final = 123
QDZ3: Final = 124
QDZ4: Final = 125
QDZ6: Final = 126
QDZ7: Final = 127
QDZ8: Final = 128
QDZ9: Final = 129
QEZ1: Final = 130
QEZ2: Final = 131
QEZ3: Final = 132
QEZ4: Final = 133
QEZ5: Final = 134
QHZ1: Final = 135
QHZ2: Final = 136
QHZ3: Final = 137
QHZ4: Final = 138
SSZ1: Final = 139
SSZ2: Final = 140
SSZ3: Final = 141
SSZ4: Final = 142
QTZ1: Final = 143
MBELT: Final = 144

# --- MF-Tyre 6.1 / 6.2 additions (appended: the MF 5.2 indices above never move) ------
# FITTYP: the version field (6 / 21: MF 5.2, 61: MF 6.1, 62: MF 6.2);
# ALPHA_STAR: 1.0 for MFeval's alpha-star definition (useMode x2x), else 0.0
# [MODEL]
FITTYP: Final = 145
ALPHA_STAR: Final = 146
# [OPERATING_CONDITIONS]
INFLPRES: Final = 147
NOMPRES: Final = 148
# [INFLATION_PRESSURE_RANGE]
PRESMIN: Final = 149
PRESMAX: Final = 150
# [VERTICAL]
PFZ1: Final = 151
# [STRUCTURAL]
LONGITUDINAL_STIFFNESS: Final = 152
LATERAL_STIFFNESS: Final = 153
PCFX1: Final = 154
PCFX2: Final = 155
PCFX3: Final = 156
PCFY1: Final = 157
PCFY2: Final = 158
PCFY3: Final = 159
# [SCALING_COEFFICIENTS]
LKYC: Final = 160
LKZC: Final = 161
# [LONGITUDINAL_COEFFICIENTS]
PPX1: Final = 162
PPX2: Final = 163
PPX3: Final = 164
PPX4: Final = 165
RBX3: Final = 166
# [LATERAL_COEFFICIENTS]
PEY5: Final = 167
PKY4: Final = 168
PKY5: Final = 169
PKY6: Final = 170
PKY7: Final = 171
PPY1: Final = 172
PPY2: Final = 173
PPY3: Final = 174
PPY4: Final = 175
PPY5: Final = 176
RBY4: Final = 177
# [ROLLING_COEFFICIENTS]
QSY5: Final = 178
QSY6: Final = 179
QSY7: Final = 180
QSY8: Final = 181
# [ALIGNING_COEFFICIENTS]
QDZ10: Final = 182
QDZ11: Final = 183
PPZ1: Final = 184
PPZ2: Final = 185

#: Length of the MF 5.2 part of ``p`` (indices 0..144).
N_MF52_PARAMETERS: Final = 145

N_PARAMETERS: Final = 186


class TireIndex(IntEnum):
    """Index of each MF 5.2 coefficient in the kernel parameter vector ``p``."""

    # [MODEL]
    LONGVL = LONGVL
    VXLOW = VXLOW
    # [DIMENSION]
    UNLOADED_RADIUS = UNLOADED_RADIUS
    WIDTH = WIDTH
    ASPECT_RATIO = ASPECT_RATIO
    RIM_RADIUS = RIM_RADIUS
    RIM_WIDTH = RIM_WIDTH
    # [VERTICAL]
    FNOMIN = FNOMIN
    VERTICAL_STIFFNESS = VERTICAL_STIFFNESS
    VERTICAL_DAMPING = VERTICAL_DAMPING
    BREFF = BREFF
    DREFF = DREFF
    FREFF = FREFF
    # [LONG_SLIP_RANGE]
    KPUMIN = KPUMIN
    KPUMAX = KPUMAX
    # [SLIP_ANGLE_RANGE]
    ALPMIN = ALPMIN
    ALPMAX = ALPMAX
    # [INCLINATION_ANGLE_RANGE]
    CAMMIN = CAMMIN
    CAMMAX = CAMMAX
    # [VERTICAL_FORCE_RANGE]
    FZMIN = FZMIN
    FZMAX = FZMAX
    # [SCALING_COEFFICIENTS]
    LFZO = LFZO
    LCX = LCX
    LMUX = LMUX
    LEX = LEX
    LKX = LKX
    LHX = LHX
    LVX = LVX
    LGAX = LGAX
    LCY = LCY
    LMUY = LMUY
    LEY = LEY
    LKY = LKY
    LHY = LHY
    LVY = LVY
    LGAY = LGAY
    LTR = LTR
    LRES = LRES
    LGAZ = LGAZ
    LXAL = LXAL
    LYKA = LYKA
    LVYKA = LVYKA
    LS = LS
    LSGKP = LSGKP
    LSGAL = LSGAL
    LGYR = LGYR
    LMX = LMX
    LVMX = LVMX
    LMY = LMY
    # [LONGITUDINAL_COEFFICIENTS]
    PCX1 = PCX1
    PDX1 = PDX1
    PDX2 = PDX2
    PDX3 = PDX3
    PEX1 = PEX1
    PEX2 = PEX2
    PEX3 = PEX3
    PEX4 = PEX4
    PKX1 = PKX1
    PKX2 = PKX2
    PKX3 = PKX3
    PHX1 = PHX1
    PHX2 = PHX2
    PVX1 = PVX1
    PVX2 = PVX2
    RBX1 = RBX1
    RBX2 = RBX2
    RCX1 = RCX1
    REX1 = REX1
    REX2 = REX2
    RHX1 = RHX1
    PTX1 = PTX1
    PTX2 = PTX2
    PTX3 = PTX3
    # [OVERTURNING_COEFFICIENTS]
    QSX1 = QSX1
    QSX2 = QSX2
    QSX3 = QSX3
    # [LATERAL_COEFFICIENTS]
    PCY1 = PCY1
    PDY1 = PDY1
    PDY2 = PDY2
    PDY3 = PDY3
    PEY1 = PEY1
    PEY2 = PEY2
    PEY3 = PEY3
    PEY4 = PEY4
    PKY1 = PKY1
    PKY2 = PKY2
    PKY3 = PKY3
    PHY1 = PHY1
    PHY2 = PHY2
    PHY3 = PHY3
    PVY1 = PVY1
    PVY2 = PVY2
    PVY3 = PVY3
    PVY4 = PVY4
    RBY1 = RBY1
    RBY2 = RBY2
    RBY3 = RBY3
    RCY1 = RCY1
    REY1 = REY1
    REY2 = REY2
    RHY1 = RHY1
    RHY2 = RHY2
    RVY1 = RVY1
    RVY2 = RVY2
    RVY3 = RVY3
    RVY4 = RVY4
    RVY5 = RVY5
    RVY6 = RVY6
    PTY1 = PTY1
    PTY2 = PTY2
    # [ROLLING_COEFFICIENTS]
    QSY1 = QSY1
    QSY2 = QSY2
    QSY3 = QSY3
    QSY4 = QSY4
    # [ALIGNING_COEFFICIENTS]
    QBZ1 = QBZ1
    QBZ2 = QBZ2
    QBZ3 = QBZ3
    QBZ4 = QBZ4
    QBZ5 = QBZ5
    QBZ9 = QBZ9
    QBZ10 = QBZ10
    QCZ1 = QCZ1
    QDZ1 = QDZ1
    QDZ2 = QDZ2
    QDZ3 = QDZ3
    QDZ4 = QDZ4
    QDZ6 = QDZ6
    QDZ7 = QDZ7
    QDZ8 = QDZ8
    QDZ9 = QDZ9
    QEZ1 = QEZ1
    QEZ2 = QEZ2
    QEZ3 = QEZ3
    QEZ4 = QEZ4
    QEZ5 = QEZ5
    QHZ1 = QHZ1
    QHZ2 = QHZ2
    QHZ3 = QHZ3
    QHZ4 = QHZ4
    SSZ1 = SSZ1
    SSZ2 = SSZ2
    SSZ3 = SSZ3
    SSZ4 = SSZ4
    QTZ1 = QTZ1
    MBELT = MBELT
    # MF-Tyre 6.1 / 6.2 additions
    FITTYP = FITTYP
    ALPHA_STAR = ALPHA_STAR
    INFLPRES = INFLPRES
    NOMPRES = NOMPRES
    PRESMIN = PRESMIN
    PRESMAX = PRESMAX
    PFZ1 = PFZ1
    LONGITUDINAL_STIFFNESS = LONGITUDINAL_STIFFNESS
    LATERAL_STIFFNESS = LATERAL_STIFFNESS
    PCFX1 = PCFX1
    PCFX2 = PCFX2
    PCFX3 = PCFX3
    PCFY1 = PCFY1
    PCFY2 = PCFY2
    PCFY3 = PCFY3
    LKYC = LKYC
    LKZC = LKZC
    PPX1 = PPX1
    PPX2 = PPX2
    PPX3 = PPX3
    PPX4 = PPX4
    RBX3 = RBX3
    PEY5 = PEY5
    PKY4 = PKY4
    PKY5 = PKY5
    PKY6 = PKY6
    PKY7 = PKY7
    PPY1 = PPY1
    PPY2 = PPY2
    PPY3 = PPY3
    PPY4 = PPY4
    PPY5 = PPY5
    RBY4 = RBY4
    QSY5 = QSY5
    QSY6 = QSY6
    QSY7 = QSY7
    QSY8 = QSY8
    QDZ10 = QDZ10
    QDZ11 = QDZ11
    PPZ1 = PPZ1
    PPZ2 = PPZ2


#: ADAMS ``.tir`` section of each parameter (the reader accepts a key in any section).
SECTIONS: Final = MappingProxyType(
    {
        "LONGVL": "MODEL",
        "VXLOW": "MODEL",
        "UNLOADED_RADIUS": "DIMENSION",
        "WIDTH": "DIMENSION",
        "ASPECT_RATIO": "DIMENSION",
        "RIM_RADIUS": "DIMENSION",
        "RIM_WIDTH": "DIMENSION",
        "FNOMIN": "VERTICAL",
        "VERTICAL_STIFFNESS": "VERTICAL",
        "VERTICAL_DAMPING": "VERTICAL",
        "BREFF": "VERTICAL",
        "DREFF": "VERTICAL",
        "FREFF": "VERTICAL",
        "KPUMIN": "LONG_SLIP_RANGE",
        "KPUMAX": "LONG_SLIP_RANGE",
        "ALPMIN": "SLIP_ANGLE_RANGE",
        "ALPMAX": "SLIP_ANGLE_RANGE",
        "CAMMIN": "INCLINATION_ANGLE_RANGE",
        "CAMMAX": "INCLINATION_ANGLE_RANGE",
        "FZMIN": "VERTICAL_FORCE_RANGE",
        "FZMAX": "VERTICAL_FORCE_RANGE",
        "LFZO": "SCALING_COEFFICIENTS",
        "LCX": "SCALING_COEFFICIENTS",
        "LMUX": "SCALING_COEFFICIENTS",
        "LEX": "SCALING_COEFFICIENTS",
        "LKX": "SCALING_COEFFICIENTS",
        "LHX": "SCALING_COEFFICIENTS",
        "LVX": "SCALING_COEFFICIENTS",
        "LGAX": "SCALING_COEFFICIENTS",
        "LCY": "SCALING_COEFFICIENTS",
        "LMUY": "SCALING_COEFFICIENTS",
        "LEY": "SCALING_COEFFICIENTS",
        "LKY": "SCALING_COEFFICIENTS",
        "LHY": "SCALING_COEFFICIENTS",
        "LVY": "SCALING_COEFFICIENTS",
        "LGAY": "SCALING_COEFFICIENTS",
        "LTR": "SCALING_COEFFICIENTS",
        "LRES": "SCALING_COEFFICIENTS",
        "LGAZ": "SCALING_COEFFICIENTS",
        "LXAL": "SCALING_COEFFICIENTS",
        "LYKA": "SCALING_COEFFICIENTS",
        "LVYKA": "SCALING_COEFFICIENTS",
        "LS": "SCALING_COEFFICIENTS",
        "LSGKP": "SCALING_COEFFICIENTS",
        "LSGAL": "SCALING_COEFFICIENTS",
        "LGYR": "SCALING_COEFFICIENTS",
        "LMX": "SCALING_COEFFICIENTS",
        "LVMX": "SCALING_COEFFICIENTS",
        "LMY": "SCALING_COEFFICIENTS",
        "PCX1": "LONGITUDINAL_COEFFICIENTS",
        "PDX1": "LONGITUDINAL_COEFFICIENTS",
        "PDX2": "LONGITUDINAL_COEFFICIENTS",
        "PDX3": "LONGITUDINAL_COEFFICIENTS",
        "PEX1": "LONGITUDINAL_COEFFICIENTS",
        "PEX2": "LONGITUDINAL_COEFFICIENTS",
        "PEX3": "LONGITUDINAL_COEFFICIENTS",
        "PEX4": "LONGITUDINAL_COEFFICIENTS",
        "PKX1": "LONGITUDINAL_COEFFICIENTS",
        "PKX2": "LONGITUDINAL_COEFFICIENTS",
        "PKX3": "LONGITUDINAL_COEFFICIENTS",
        "PHX1": "LONGITUDINAL_COEFFICIENTS",
        "PHX2": "LONGITUDINAL_COEFFICIENTS",
        "PVX1": "LONGITUDINAL_COEFFICIENTS",
        "PVX2": "LONGITUDINAL_COEFFICIENTS",
        "RBX1": "LONGITUDINAL_COEFFICIENTS",
        "RBX2": "LONGITUDINAL_COEFFICIENTS",
        "RCX1": "LONGITUDINAL_COEFFICIENTS",
        "REX1": "LONGITUDINAL_COEFFICIENTS",
        "REX2": "LONGITUDINAL_COEFFICIENTS",
        "RHX1": "LONGITUDINAL_COEFFICIENTS",
        "PTX1": "LONGITUDINAL_COEFFICIENTS",
        "PTX2": "LONGITUDINAL_COEFFICIENTS",
        "PTX3": "LONGITUDINAL_COEFFICIENTS",
        "QSX1": "OVERTURNING_COEFFICIENTS",
        "QSX2": "OVERTURNING_COEFFICIENTS",
        "QSX3": "OVERTURNING_COEFFICIENTS",
        "PCY1": "LATERAL_COEFFICIENTS",
        "PDY1": "LATERAL_COEFFICIENTS",
        "PDY2": "LATERAL_COEFFICIENTS",
        "PDY3": "LATERAL_COEFFICIENTS",
        "PEY1": "LATERAL_COEFFICIENTS",
        "PEY2": "LATERAL_COEFFICIENTS",
        "PEY3": "LATERAL_COEFFICIENTS",
        "PEY4": "LATERAL_COEFFICIENTS",
        "PKY1": "LATERAL_COEFFICIENTS",
        "PKY2": "LATERAL_COEFFICIENTS",
        "PKY3": "LATERAL_COEFFICIENTS",
        "PHY1": "LATERAL_COEFFICIENTS",
        "PHY2": "LATERAL_COEFFICIENTS",
        "PHY3": "LATERAL_COEFFICIENTS",
        "PVY1": "LATERAL_COEFFICIENTS",
        "PVY2": "LATERAL_COEFFICIENTS",
        "PVY3": "LATERAL_COEFFICIENTS",
        "PVY4": "LATERAL_COEFFICIENTS",
        "RBY1": "LATERAL_COEFFICIENTS",
        "RBY2": "LATERAL_COEFFICIENTS",
        "RBY3": "LATERAL_COEFFICIENTS",
        "RCY1": "LATERAL_COEFFICIENTS",
        "REY1": "LATERAL_COEFFICIENTS",
        "REY2": "LATERAL_COEFFICIENTS",
        "RHY1": "LATERAL_COEFFICIENTS",
        "RHY2": "LATERAL_COEFFICIENTS",
        "RVY1": "LATERAL_COEFFICIENTS",
        "RVY2": "LATERAL_COEFFICIENTS",
        "RVY3": "LATERAL_COEFFICIENTS",
        "RVY4": "LATERAL_COEFFICIENTS",
        "RVY5": "LATERAL_COEFFICIENTS",
        "RVY6": "LATERAL_COEFFICIENTS",
        "PTY1": "LATERAL_COEFFICIENTS",
        "PTY2": "LATERAL_COEFFICIENTS",
        "QSY1": "ROLLING_COEFFICIENTS",
        "QSY2": "ROLLING_COEFFICIENTS",
        "QSY3": "ROLLING_COEFFICIENTS",
        "QSY4": "ROLLING_COEFFICIENTS",
        "QBZ1": "ALIGNING_COEFFICIENTS",
        "QBZ2": "ALIGNING_COEFFICIENTS",
        "QBZ3": "ALIGNING_COEFFICIENTS",
        "QBZ4": "ALIGNING_COEFFICIENTS",
        "QBZ5": "ALIGNING_COEFFICIENTS",
        "QBZ9": "ALIGNING_COEFFICIENTS",
        "QBZ10": "ALIGNING_COEFFICIENTS",
        "QCZ1": "ALIGNING_COEFFICIENTS",
        "QDZ1": "ALIGNING_COEFFICIENTS",
        "QDZ2": "ALIGNING_COEFFICIENTS",
        "QDZ3": "ALIGNING_COEFFICIENTS",
        "QDZ4": "ALIGNING_COEFFICIENTS",
        "QDZ6": "ALIGNING_COEFFICIENTS",
        "QDZ7": "ALIGNING_COEFFICIENTS",
        "QDZ8": "ALIGNING_COEFFICIENTS",
        "QDZ9": "ALIGNING_COEFFICIENTS",
        "QEZ1": "ALIGNING_COEFFICIENTS",
        "QEZ2": "ALIGNING_COEFFICIENTS",
        "QEZ3": "ALIGNING_COEFFICIENTS",
        "QEZ4": "ALIGNING_COEFFICIENTS",
        "QEZ5": "ALIGNING_COEFFICIENTS",
        "QHZ1": "ALIGNING_COEFFICIENTS",
        "QHZ2": "ALIGNING_COEFFICIENTS",
        "QHZ3": "ALIGNING_COEFFICIENTS",
        "QHZ4": "ALIGNING_COEFFICIENTS",
        "SSZ1": "ALIGNING_COEFFICIENTS",
        "SSZ2": "ALIGNING_COEFFICIENTS",
        "SSZ3": "ALIGNING_COEFFICIENTS",
        "SSZ4": "ALIGNING_COEFFICIENTS",
        "QTZ1": "ALIGNING_COEFFICIENTS",
        "MBELT": "ALIGNING_COEFFICIENTS",
        "FITTYP": "MODEL",
        "ALPHA_STAR": "MODEL",
        "INFLPRES": "OPERATING_CONDITIONS",
        "NOMPRES": "OPERATING_CONDITIONS",
        "PRESMIN": "INFLATION_PRESSURE_RANGE",
        "PRESMAX": "INFLATION_PRESSURE_RANGE",
        "PFZ1": "VERTICAL",
        "LONGITUDINAL_STIFFNESS": "STRUCTURAL",
        "LATERAL_STIFFNESS": "STRUCTURAL",
        "PCFX1": "STRUCTURAL",
        "PCFX2": "STRUCTURAL",
        "PCFX3": "STRUCTURAL",
        "PCFY1": "STRUCTURAL",
        "PCFY2": "STRUCTURAL",
        "PCFY3": "STRUCTURAL",
        "LKYC": "SCALING_COEFFICIENTS",
        "LKZC": "SCALING_COEFFICIENTS",
        "PPX1": "LONGITUDINAL_COEFFICIENTS",
        "PPX2": "LONGITUDINAL_COEFFICIENTS",
        "PPX3": "LONGITUDINAL_COEFFICIENTS",
        "PPX4": "LONGITUDINAL_COEFFICIENTS",
        "RBX3": "LONGITUDINAL_COEFFICIENTS",
        "PEY5": "LATERAL_COEFFICIENTS",
        "PKY4": "LATERAL_COEFFICIENTS",
        "PKY5": "LATERAL_COEFFICIENTS",
        "PKY6": "LATERAL_COEFFICIENTS",
        "PKY7": "LATERAL_COEFFICIENTS",
        "PPY1": "LATERAL_COEFFICIENTS",
        "PPY2": "LATERAL_COEFFICIENTS",
        "PPY3": "LATERAL_COEFFICIENTS",
        "PPY4": "LATERAL_COEFFICIENTS",
        "PPY5": "LATERAL_COEFFICIENTS",
        "RBY4": "LATERAL_COEFFICIENTS",
        "QSY5": "ROLLING_COEFFICIENTS",
        "QSY6": "ROLLING_COEFFICIENTS",
        "QSY7": "ROLLING_COEFFICIENTS",
        "QSY8": "ROLLING_COEFFICIENTS",
        "QDZ10": "ALIGNING_COEFFICIENTS",
        "QDZ11": "ALIGNING_COEFFICIENTS",
        "PPZ1": "ALIGNING_COEFFICIENTS",
        "PPZ2": "ALIGNING_COEFFICIENTS",
    }
)
