"""Every bound the road readers put on their input, in one place, each with why it is that number.

A file beyond a bound is refused in one line: by its size before it is opened, by a line or a
count where the reader meets it, by a length or a coefficient before anything is allocated for
it. So no input makes a reader run for minutes or fill the memory (issue 25: a 10 MB line of a
geometry CSV ran past 300 s at 2.3 GB; an OpenDRIVE lane of 1e12 m asked for 14.6 TiB).
"""

from __future__ import annotations

# ----- roads in general ------------------------------------------------------------------------
#: Most samples in one road: 100 km at 0.01 m, about 2 GB while the generator makes it (a
#: 10 000 km road once took all 23 GB of a machine and was killed without a word).
MAX_SAMPLES = 10_000_000
#: The longest road read [m]: the generator's longest (MAX_SAMPLES at its 0.01 m), far beyond
#: any one road of an OpenDRIVE network or a CRG survey (a few km). OpenDRIVE positions,
#: lengths and offsets beyond it are refused before anything is sampled along them.
MAX_ROAD_LENGTH_M = 100_000.0
#: The design IRIs the generator makes [m/km]. The IRI scale's roughest roads (eroded unpaved
#: tracks) are about 20 m/km and the smoothest new pavements about 0.5; below 0.001 m/km the
#: heights are nanometres and the spectrum underflows, and at 1e300 m/km the generator's
#: calibration overflowed (issue 25): both bounds lie far outside any road.
MIN_IRI_M_PER_KM = 1e-3
MAX_IRI_M_PER_KM = 100.0

# ----- profile files (profile_io.py; RoadProfile.fmu's C reader has the same) ------------------
#: The widest sample line a profile needs [bytes]: the harness writes at most 51 (three numbers
#: of 9 significant digits with sign and exponent, two commas and a newline; ERD: 36); the rest
#: is room for CRLF, quotes and blanks.
MAX_SAMPLE_LINE_BYTES = 64
#: The largest profile file read [bytes]: the longest road the harness makes, in lines of that
#: width.
MAX_PROFILE_BYTES = MAX_SAMPLES * MAX_SAMPLE_LINE_BYTES
#: The longest line a profile may have [bytes], its '\n' not counted: the longest the harness
#: writes is a metadata line (an ERD COMMENT or TITLE, the older CSV's '# {json}'), a few hundred
#: bytes and the source's path; the rest is room for any title.
MAX_LINE_BYTES = 1 << 20
#: The first bytes of a file, checked for NUL bytes before anything is parsed [bytes].
FIRST_BLOCK_BYTES = 1 << 16

# ----- geometry CSV (geometry.py) --------------------------------------------------------------
#: The largest geometry CSV read [bytes]: a station per profile sample at most, in lines as wide
#: as a profile's (the harness writes x,crossfall,curvature in at most 50 bytes a line).
MAX_GEOMETRY_BYTES = MAX_SAMPLES * MAX_SAMPLE_LINE_BYTES
#: The longest line of a geometry CSV [bytes], its '\n' not counted: a data line needs 50, a
#: '#' comment line gets room for a paragraph. A header line is split into columns by pandas,
#: which took 19 s for 200 KB of them and ran past 300 s at 2.3 GB for 10 MB.
MAX_GEOMETRY_LINE_BYTES = 4096

# ----- OpenDRIVE (opendrive.py) ----------------------------------------------------------------
#: The largest .xodr file read [bytes]. ElementTree holds about ten times a file's size; a whole
#: city network is tens of MB, a 100 km road with a record every metre about 30 MB.
MAX_OPENDRIVE_BYTES = 256 * 1024 * 1024
#: Most XML elements in a file: a network of 20 000 roads of 100 records each. ElementTree takes
#: about 500 bytes an element, so this bounds the tree to about 1 GB whatever the file's size.
MAX_OPENDRIVE_ELEMENTS = 2_000_000
#: Most records of one kind in the road read (plan-view geometries, lane sections, the width,
#: offset, elevation, superelevation and crossfall records): one every 0.5 m of the longest
#: road. Each is read in linear time, so this bounds the time, not the growth.
MAX_OPENDRIVE_RECORDS = 200_000
#: Most stations sampled along an OpenDRIVE lane: 100 km at 0.1 m (the commands take 1 m). Each
#: takes about 1 kB while it is read (integration nodes at half the spacing, Gauss points).
MAX_OPENDRIVE_STATIONS = 1_000_000
#: The sharpest reference-line curvature read [1/m], a 1 m radius: no road's reference line
#: bends that tightly (the models take 1/10 m at the lane, geometry.py), and it keeps 1 - t
#: kappa, a spiral's ramp and the lane's length finite (1e300 was an internal error).
MAX_REFERENCE_CURVATURE_1_M = 1.0
#: The largest coefficient of an OpenDRIVE cubic (poly3, paramPoly3, width, laneOffset,
#: elevation, superelevation, crossfall) in SI units (m, rad, per m^k): beyond any road's, and
#: small enough that a cubic over the longest road (1e5 m, cubed 1e15) stays far below float
#: overflow (a paramPoly3 of 1e300 was an internal error).
MAX_OPENDRIVE_COEFFICIENT = 1e6

# ----- OpenCRG (opencrg.py) --------------------------------------------------------------------
#: The largest CRG file read [bytes], as for profile files: the library holds the grid in memory
#: and pycrg hands it out once more as float64, so reading takes about three times a binary
#: file's size.
MAX_CRG_BYTES = 640_000_000
#: The header (everything before the data: the first '$$$$' line outside any section) must end
#: within this many bytes; the samples' headers are 4-10 kB, a long $CT comment a few more.
MAX_CRG_HEADER_BYTES = 1 << 20
#: The longest header line [bytes], its line end not counted: the OpenCRG C loader reads the
#: header in pieces of at most 1023 bytes (crgLoader.c: `char buffer[dCrgLoaderBufferLen]` with
#: `#define dCrgLoaderBufferLen 1024`, filled by getLineFromData up to dstSize - 1), so it reads
#: a longer line as two lines where pycrg's read_header, which the checks use, reads one: a
#: '*' comment of 1023 bytes hid a REFERENCE_LINE_INCREMENT from the checks, not from the loader.
MAX_CRG_HEADER_LINE_BYTES = 1023
