"""Error and warning messages, asserted as the whole rendered text.

Every case runs the CLI in-process on a file ``m.mbs`` in a temporary folder
and checks the exit status (1), that nothing is printed on standard output,
and the exact text on standard error: ``FILE:LINE:COL: error: MESSAGE``, the
source line, the caret line, and any notes.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from conftest import EXAMPLES

# A small preamble most cases build on (lines 1 to 3).
H = "var x in [-5, 5], y in [-5, 5]\nangle g1 as (c1, s1), g2\nconst l1 = 2\n"

CASES = [
    pytest.param(
        H + 'eq x = * y\n',
        """\
m.mbs:4:8: error: unexpected '*'; expected an expression
    4 | eq x = * y
      |        ^
""",
        id='syntax_expected_in_words'),
    pytest.param(
        H + 'var z in [0, 1\neq x = z\n',
        """\
m.mbs:4:15: error: missing ']' to close the '[' at line 4, column 10
    4 | var z in [0, 1
      |               ^
m.mbs:4:10: note: the '[' is here
    4 | var z in [0, 1
      |          ^
""",
        id='missing_bracket'),
    pytest.param(
        H + 'eq x = cos(g1\n',
        """\
m.mbs:4:14: error: missing ')' to close the '(' at line 4, column 11
    4 | eq x = cos(g1
      |              ^
m.mbs:4:11: note: the '(' is here
    4 | eq x = cos(g1
      |           ^
""",
        id='missing_paren_eof'),
    pytest.param(
        H + 'eq x = (y + 1\neq y = 2\n',
        """\
m.mbs:4:14: error: missing ')' to close the '(' at line 4, column 8
    4 | eq x = (y + 1
      |              ^
m.mbs:4:8: note: the '(' is here
    4 | eq x = (y + 1
      |        ^
""",
        id='missing_paren_next_statement'),
    pytest.param(
        H + 'limt g1 in [0, 1]\n',
        """\
m.mbs:4:1: error: unknown statement 'limt'; did you mean 'limit'?
    4 | limt g1 in [0, 1]
      | ^~~~
""",
        id='unknown_statement'),
    pytest.param(
        H + 'foo x = y\n',
        """\
m.mbs:4:1: error: unknown statement 'foo'; a statement begins with mechanism, const, angle, var, eq, limit, output, input, singular, planar, spatial, body, point, revolute, prismatic, spherical, universal, leg, rod, patch, bound, section
    4 | foo x = y
      | ^~~
""",
        id='unknown_statement_no_suggestion'),
    pytest.param(
        H + 'eq x = 2 y\n',
        """\
m.mbs:4:10: error: unexpected name 'y' after a complete statement; is an operator missing?
    4 | eq x = 2 y
      |          ^
""",
        id='name_after_complete_statement'),
    pytest.param(
        H + 'eq x == y\n',
        """\
m.mbs:4:7: error: unexpected '='; an equation is written with a single '='
    4 | eq x == y
      |       ^
""",
        id='double_equal'),
    pytest.param(
        H + 'eq x = y @ 2\n',
        """\
m.mbs:4:10: error: unexpected character '@'
    4 | eq x = y @ 2
      |          ^
""",
        id='unexpected_character'),
    pytest.param(
        'var x in {0, 1}\n',
        """\
m.mbs:1:10: error: unexpected character '{'; ranges are written [lo, hi]
    1 | var x in {0, 1}
      |          ^
""",
        id='braces_for_range'),
    pytest.param(
        H + 'eq x = y\noutput\n',
        """\
m.mbs:5:7: error: unexpected end of file after 'output'; expected a name
    5 | output
      |       ^
""",
        id='eof_after_keyword'),
    pytest.param(
        H + 'eq x =\neq y = 1\n',
        """\
m.mbs:5:1: error: unexpected 'eq'; the statement before it is incomplete: expected an expression
    5 | eq y = 1
      | ^~
""",
        id='statement_incomplete'),
    pytest.param(
        H + 'eq x = l1 + z\n',
        """\
m.mbs:4:13: error: undeclared name 'z'
    4 | eq x = l1 + z
      |             ^
""",
        id='undeclared_name'),
    pytest.param(
        H + 'eq x = yy + 1\n',
        """\
m.mbs:4:8: error: undeclared name 'yy'; did you mean 'y'?
    4 | eq x = yy + 1
      |        ^~
""",
        id='undeclared_name_did_you_mean'),
    pytest.param(
        H + 'var x in [0, 1]\neq x = y\n',
        """\
m.mbs:4:5: error: 'x' is already declared
    4 | var x in [0, 1]
      |     ^
m.mbs:1:5: note: 'x' was first declared here
    1 | var x in [-5, 5], y in [-5, 5]
      |     ^
""",
        id='duplicate_name'),
    pytest.param(
        'var var in [0, 1]\n',
        """\
m.mbs:1:5: error: 'var' is a keyword and cannot be used as a name
    1 | var var in [0, 1]
      |     ^~~
""",
        id='keyword_as_name'),
    pytest.param(
        H + 'eq x = none + y\n',
        """\
m.mbs:4:8: error: 'none' is a keyword and cannot be used as a name
    4 | eq x = none + y
      |        ^~~~
""",
        id='keyword_as_name_in_expression'),
    pytest.param(
        H + 'const pi = 3\neq x = y\n',
        """\
m.mbs:4:7: error: 'pi' is a built-in constant and cannot be redefined
    4 | const pi = 3
      |       ^~
""",
        id='builtin_redefined'),
    pytest.param(
        H + 'var z in [1, 1]\neq x = z\n',
        """\
m.mbs:4:10: error: the range of variable 'z' is empty: both bounds are 1 (use 'const' for a fixed value)
    4 | var z in [1, 1]
      |          ^~~~~~
""",
        id='empty_range'),
    pytest.param(
        H + 'var z in [1, 0]\neq x = z\n',
        """\
m.mbs:4:10: error: the range of variable 'z' is reversed: 1 > 0 (write [lo, hi] with lo < hi)
    4 | var z in [1, 0]
      |          ^~~~~~
""",
        id='reversed_range'),
    pytest.param(
        H + 'eq x = cos(g1)\nlimit g1 in [1, -1]\n',
        """\
m.mbs:5:13: error: the range of the angle limit is reversed: 1 > -1 (write [lo, hi] with lo < hi)
    5 | limit g1 in [1, -1]
      |             ^~~~~~~
""",
        id='reversed_limit'),
    pytest.param(
        H + 'eq x = y\nlimit x in [2, 2]\n',
        """\
m.mbs:5:12: error: the range of the limit on 'x' is empty: both bounds are 2 (use 'const' for a fixed value)
    5 | limit x in [2, 2]
      |            ^~~~~~
""",
        id='empty_limit'),
    pytest.param(
        H + 'eq x = cos(g1)\nlimit g1 in [-4, 4]\n',
        """\
m.mbs:5:13: error: the angle limit spans 8 rad, 2π or more: it does not restrict the angle (bounds are in radians; use 60*deg for degrees)
    5 | limit g1 in [-4, 4]
      |             ^~~~~~~
""",
        id='angle_limit_too_wide'),
    pytest.param(
        H + 'eq x = y + g1\n',
        """\
m.mbs:4:12: error: angle 'g1' can only appear inside sin() or cos(); use cos(g1), sin(g1) or its variables c1, s1
    4 | eq x = y + g1
      |            ^~
""",
        id='angle_outside_sin_cos'),
    pytest.param(
        H + 'eq x = cos(y)\n',
        """\
m.mbs:4:12: error: cos() of a non-angle: 'y' is a variable, not an angle (declare it with 'angle', or use an angle's cosine and sine variables directly)
    4 | eq x = cos(y)
      |            ^
""",
        id='cos_of_non_angle'),
    pytest.param(
        H + 'eq 1/x = y\n',
        """\
m.mbs:4:6: error: division by an expression in the variables: equations must be polynomial (multiply both sides instead)
    4 | eq 1/x = y
      |      ^
""",
        id='division_by_variable'),
    pytest.param(
        H + 'eq x^-1 = y\n',
        """\
m.mbs:4:6: error: negative power (-1) of a variable expression: equations must be polynomial
    4 | eq x^-1 = y
      |      ^~
""",
        id='negative_power'),
    pytest.param(
        H + 'eq x^0.5 = y\n',
        """\
m.mbs:4:6: error: the power of a variable expression must be a non-negative integer, not 1/2
    4 | eq x^0.5 = y
      |      ^~~
""",
        id='fractional_power'),
    pytest.param(
        H + 'eq x^y = 1\n',
        """\
m.mbs:4:6: error: the exponent must be a constant: a symbolic power is not polynomial
    4 | eq x^y = 1
      |      ^
""",
        id='symbolic_power'),
    pytest.param(
        H + 'eq x^1000 = y\n',
        """\
m.mbs:4:6: error: the power 1000 of a variable expression is too large (at most 32)
    4 | eq x^1000 = y
      |      ^~~~
""",
        id='power_too_large'),
    pytest.param(
        H + 'eq sqrt(x) = y\n',
        """\
m.mbs:4:9: error: sqrt() of a variable is not polynomial; only sin() and cos() of angles may appear in equations
    4 | eq sqrt(x) = y
      |         ^
""",
        id='sqrt_of_variable'),
    pytest.param(
        H + 'eq x = sine(g1)\n',
        """\
m.mbs:4:8: error: unknown function 'sine'; did you mean 'sin'?
    4 | eq x = sine(g1)
      |        ^~~~
""",
        id='unknown_function_did_you_mean'),
    pytest.param(
        H + 'eq x = foo(y)\n',
        """\
m.mbs:4:8: error: unknown function 'foo'; the functions are sqrt, sin, cos, tan, asin, acos, atan, atan2, exp, log, abs
    4 | eq x = foo(y)
      |        ^~~
""",
        id='unknown_function'),
    pytest.param(
        H + 'eq x = l1(y)\n',
        """\
m.mbs:4:8: error: 'l1' is not a function
    4 | eq x = l1(y)
      |        ^~
""",
        id='not_a_function'),
    pytest.param(
        H + 'eq x = sqrt + y\n',
        """\
m.mbs:4:8: error: 'sqrt' is a function; call it as sqrt(...)
    4 | eq x = sqrt + y
      |        ^~~~
""",
        id='function_without_call'),
    pytest.param(
        H + 'eq x = sin(g1, g2)\n',
        """\
m.mbs:4:8: error: sin() takes 1 argument, got 2
    4 | eq x = sin(g1, g2)
      |        ^~~~~~~~~~~
""",
        id='wrong_arity'),
    pytest.param(
        H + 'eq x = y\nlimit x*y in [0, 1]\n',
        """\
m.mbs:5:7: error: a limit applies to a single variable or to an integer combination of angles such as g2 - g1; here 'x' is a variable inside an expression
    5 | limit x*y in [0, 1]
      |       ^
""",
        id='limit_on_expression'),
    pytest.param(
        H + 'eq x = y\nlimit l1 in [0, 1]\n',
        """\
m.mbs:5:7: error: 'l1' is a constant; a limit applies to a variable or to an angle combination such as g2 - g1
    5 | limit l1 in [0, 1]
      |       ^~
""",
        id='limit_on_constant'),
    pytest.param(
        H + 'eq x = y\nlimit 2*pi in [0, 1]\n',
        """\
m.mbs:5:7: error: a limit applies to a variable or to an angle combination; this expression is constant
    5 | limit 2*pi in [0, 1]
      |       ^~~~
""",
        id='limit_on_constant_expression'),
    pytest.param(
        H + 'eq x = cos(g1) + y\nlimit sin(g1) in [0, 1]\n',
        """\
m.mbs:5:7: error: the limited expression must be an integer combination of angles plus a constant
    5 | limit sin(g1) in [0, 1]
      |       ^~~~~~~
""",
        id='limit_on_function'),
    pytest.param(
        H + 'eq x = cos(g1) + y\nlimit g1 in [0, x]\n',
        """\
m.mbs:5:17: error: 'x' is a variable; a constant expression is needed here
    5 | limit g1 in [0, x]
      |                 ^
""",
        id='limit_bound_not_constant'),
    pytest.param(
        H + 'eq x = cos(g1)\nsingular wrt g1, c1\n',
        """\
m.mbs:5:18: error: 'c1' is listed twice: angle 'g1' already stands for c1 and s1
    5 | singular wrt g1, c1
      |                  ^~
""",
        id='wrt_angle_and_its_variable'),
    pytest.param(
        H + 'eq x = cos(g1) + cos(g2)\nlimit L: g1 in [0, 1]\nlimit L: g2 in [0, 1]\n',
        """\
m.mbs:6:7: error: limit label 'L' is used twice
    6 | limit L: g2 in [0, 1]
      |       ^
m.mbs:5:7: note: first used here
    5 | limit L: g1 in [0, 1]
      |       ^
""",
        id='limit_label_twice'),
    pytest.param(
        H + 'eq x = y\nsingular wrt z\n',
        """\
m.mbs:5:14: error: 'singular wrt' names 'z', which is not declared
    5 | singular wrt z
      |              ^
""",
        id='wrt_unknown'),
    pytest.param(
        H + 'eq x = y\nsingular wrt outputs\n',
        """\
m.mbs:5:1: error: 'singular wrt outputs' but no 'output' statement declares any outputs
    5 | singular wrt outputs
      | ^~~~~~~~~~~~~~~~~~~~
""",
        id='wrt_outputs_without_outputs'),
    pytest.param(
        H + 'eq x = y\nsingular wrt x\nsingular wrt y\n',
        """\
m.mbs:6:1: error: 'singular wrt' appears twice
    6 | singular wrt y
      | ^~~~~~~~~~~~~~
m.mbs:5:1: note: first given here
    5 | singular wrt x
      | ^~~~~~~~~~~~~~
""",
        id='singular_twice'),
    pytest.param(
        'mechanism a\nmechanism b\nvar x in [0, 1]\neq x^2 = 1\n',
        """\
m.mbs:2:1: error: a file describes one mechanism: 'mechanism' appears twice
    2 | mechanism b
      | ^~~~~~~~~~~
m.mbs:1:1: note: first named here
    1 | mechanism a
      | ^~~~~~~~~~~
""",
        id='mechanism_twice'),
    pytest.param(
        H + 'const k = 1/(l1-l1)\neq x = k*y\n',
        """\
m.mbs:4:14: error: division by zero
    4 | const k = 1/(l1-l1)
      |              ^~~~~
""",
        id='division_by_zero_const'),
    pytest.param(
        H + 'const k = sqrt(-1)\neq x = k*y\n',
        """\
m.mbs:4:11: error: sqrt(-1) has no real finite value (it is I)
    4 | const k = sqrt(-1)
      |           ^~~~~~~~
""",
        id='sqrt_negative_const'),
    pytest.param(
        'const a = b + 1, b = 2\nvar x in [0, 1]\neq x = a\n',
        """\
m.mbs:1:11: error: constant 'b' is used before its definition
    1 | const a = b + 1, b = 2
      |           ^
m.mbs:1:18: note: 'b' is defined here
    1 | const a = b + 1, b = 2
      |                  ^
""",
        id='const_before_definition'),
    pytest.param(
        H + 'const k = x + 1\neq x = y\n',
        """\
m.mbs:4:11: error: 'x' is a variable; a constant expression is needed here
    4 | const k = x + 1
      |           ^
""",
        id='const_uses_variable'),
    pytest.param(
        H + 'eq x = 1e400*y\n',
        """\
m.mbs:4:8: error: the number 1e400 is out of range: numbers must lie between 1e-300 and 1e300
    4 | eq x = 1e400*y
      |        ^~~~~
""",
        id='number_out_of_range'),
    pytest.param(
        'var c_g in [0, 1]\nangle g\neq c_g = cos(g)\n',
        """\
m.mbs:2:7: error: 'c_g' (the default name of a variable of angle 'g') clashes with a name already declared; choose other names with 'as (C, S)'
    2 | angle g
      |       ^
m.mbs:1:5: note: 'c_g' was first declared here
    1 | var c_g in [0, 1]
      |     ^~~
""",
        id='default_angle_name_clash'),
    pytest.param(
        'var x in [0, 1], c_x in [0, 1]\neq x = c_x\nlimit x in [0, 1]\n',
        """\
m.mbs:3:7: error: 'c_x' (a default name generated by this limit) clashes with a name already declared; choose other names with 'as (A, B)'
    3 | limit x in [0, 1]
      |       ^
m.mbs:1:18: note: 'c_x' was first declared here
    1 | var x in [0, 1], c_x in [0, 1]
      |                  ^~~
""",
        id='default_limit_name_clash'),
    pytest.param(
        H + 'eq x = cos(0.5*g1)\n',
        """\
m.mbs:4:12: error: the coefficient of angle 'g1' in cos() must be an integer, not 1/2
    4 | eq x = cos(0.5*g1)
      |            ^~~~~~
""",
        id='angle_coefficient_not_integer'),
    pytest.param(
        H + 'eq x = cos(g1*g2)\n',
        """\
m.mbs:4:12: error: the argument of cos() must be linear in the angles (an integer combination such as 2*g1 - g2)
    4 | eq x = cos(g1*g2)
      |            ^~~~~
""",
        id='angle_product'),
    pytest.param(
        H + 'eq l1 = 2\n',
        """\
m.mbs:4:1: error: this equation has no variables: both sides are constant
    4 | eq l1 = 2
      | ^~~~~~~~~
""",
        id='equation_without_variables'),
    pytest.param(
        H + 'eq x = x\n',
        """\
m.mbs:4:1: error: the two sides of this equation are identical: it says nothing (its variables cancel out)
    4 | eq x = x
      | ^~~~~~~~
""",
        id='equation_identity'),
    pytest.param(
        H + 'eq x = y\noutput l1\n',
        """\
m.mbs:5:8: error: 'l1' is a constant; 'output' takes variables or angles
    5 | output l1
      |        ^~
""",
        id='role_names_constant'),
    pytest.param(
        H + 'eq x = y\ninput q\n',
        """\
m.mbs:5:7: error: 'input' names 'q', which is not declared
    5 | input q
      |       ^
""",
        id='role_names_unknown'),
    pytest.param(
        H + 'eq x = y\nlimit y in [0, 1] as (cy, sy)\neq cy = x\n',
        """\
m.mbs:6:4: error: 'cy' is generated by a limit and cannot be used in an equation
    6 | eq cy = x
      |    ^~
m.mbs:5:23: note: it is generated here
    5 | limit y in [0, 1] as (cy, sy)
      |                       ^~
""",
        id='limit_variable_in_equation'),
    pytest.param(
        H + 'output x\n',
        """\
m.mbs:1:1: error: the file has no 'eq' statement: there is no system to compile
    1 | var x in [-5, 5], y in [-5, 5]
      | ^
""",
        id='no_equation'),
    pytest.param(
        '# a comment\n// another one\n',
        """\
m.mbs:1:1: error: the file has no statements; a mechanism needs at least one 'eq'
    1 | # a comment
      | ^
""",
        id='only_comments'),
    pytest.param(
        '',
        "m.mbs:1:1: error: the file has no statements; a mechanism needs at least one 'eq'\n    1 | \n      | ^\n",
        id='empty_file'),
    pytest.param(
        H + 'eq x = y\nwrt x\n',
        """\
m.mbs:5:1: error: 'wrt' cannot begin a statement; write 'singular wrt ...'
    5 | wrt x
      | ^~~
""",
        id='kw_wrt_start'),
    pytest.param(
        H + 'eq x = y\nin [0, 1]\n',
        """\
m.mbs:5:1: error: 'in' cannot begin a statement; a statement begins with mechanism, const, angle, var, eq, limit, output, input, singular, planar, spatial, body, point, revolute, prismatic, spherical, universal, leg, rod, patch, bound, section
    5 | in [0, 1]
      | ^~
""",
        id='kw_in_start'),
    pytest.param(
        H + 'eq x = y\noutputs x\n',
        """\
m.mbs:5:1: error: 'outputs' cannot begin a statement; did you mean 'output'?
    5 | outputs x
      | ^~~~~~~
""",
        id='kw_outputs_start'),
    pytest.param(
        H + 'eq x = y\n2 = x\n',
        """\
m.mbs:5:1: error: unexpected '2' at the start of a statement; a statement begins with mechanism, const, angle, var, eq, limit, output, input, singular, planar, spatial, body, point, revolute, prismatic, spherical, universal, leg, rod, patch, bound, section
    5 | 2 = x
      | ^
""",
        id='number_start'),
    pytest.param(
        H + 'eq x = y\nsingular x\n',
        """\
m.mbs:5:10: error: unexpected 'x'; expected 'wrt'
    5 | singular x
      |          ^
""",
        id='singular_without_wrt'),
    pytest.param(
        H + 'eq x = y\nlimit x [0, 1]\n',
        """\
m.mbs:5:9: error: unexpected '['; expected an operator, '(', '.', ':' or 'in'
    5 | limit x [0, 1]
      |         ^
""",
        id='limit_without_in'),
    pytest.param(
        H + 'eq x = ((x + y)^32)^32\n',
        """\
m.mbs:4:1: error: this equation has degree 1024, too large (at most 64)
    4 | eq x = ((x + y)^32)^32
      | ^~~~~~~~~~~~~~~~~~~~~~
""",
        id='degree_too_large'),
    pytest.param(
        H + 'eq x = cos(g1)\nlimit g1 in [-1, 1] as (cr, t)\nlimit t in [0, 1]\n',
        """\
m.mbs:6:7: error: 't' is generated by a limit and cannot be limited itself; a limit applies to a declared variable or angle
    6 | limit t in [0, 1]
      |       ^
m.mbs:5:29: note: it is generated here
    5 | limit g1 in [-1, 1] as (cr, t)
      |                             ^
""",
        id='limit_on_generated_variable'),
    pytest.param(
        H + 'eq x = cos(40*g1)\n',
        """\
m.mbs:4:12: error: the coefficient of angle 'g1' in cos() is too large (40; at most 32)
    4 | eq x = cos(40*g1)
      |            ^~~~~
""",
        id='angle_multiple_too_large'),
    pytest.param(
        H + 'const k = 10^400\neq x = k*y\n',
        """\
m.mbs:4:11: error: the value of this power is too large (beyond 1e300)
    4 | const k = 10^400
      |           ^~~~~~
""",
        id='const_too_large'),
    pytest.param(
        # the base underflows a float: decided from logarithms, not by computing the power
        H + 'const k = (1e-300*1e-300)^(10^300)\neq x = k*y\n',
        """\
m.mbs:4:11: error: the value of this power is too small (below 1e-300)
    4 | const k = (1e-300*1e-300)^(10^300)
      |           ^~~~~~~~~~~~~~~~~~~~~~~~
""",
        id='power_of_a_tiny_base'),
    pytest.param(
        H + 'const k = 1.0001^100000\neq x = k*y\n',
        """\
m.mbs:4:11: error: the value of this power is too long to compute exactly (about 400005 digits; at most 1000)
    4 | const k = 1.0001^100000
      |           ^~~~~~~~~~~~~
""",
        id='power_too_long_to_compute'),
    pytest.param(
        H + 'eq x = 0.' + '0' * 1000 + '1e990*y\n',
        "m.mbs:4:8: error: the number 0.0000000000... has 1003 digits: numbers have at most "
        "1000\n"
        # a line over 400 characters: a window of 400 around the culprit (issue 17)
        "    4 | eq x = 0." + "0" * 391 + "...\n"
        "      |        ^" + "~" * 392 + "\n",
        id='number_with_too_many_digits'),
    pytest.param(
        H + 'eq x = log(0)*y\n',
        """\
m.mbs:4:8: error: log(0) has no real finite value (it is infinite)
    4 | eq x = log(0)*y
      |        ^~~~~~
""",
        id='log_of_zero'),
    pytest.param(
        H + 'eq x = y\noutput x, x\n',
        """\
m.mbs:5:11: error: 'x' is already an output
    5 | output x, x
      |           ^
""",
        id='role_twice'),
    pytest.param(
        H + 'eq x = cos(g1) + cos(g2)\nlimit g1 in [-1, 1] as (cr, t)\nlimit g2 in [-1, 1] as (cr, t2)\n',
        """\
m.mbs:6:25: error: 'cr' is already declared
    6 | limit g2 in [-1, 1] as (cr, t2)
      |                         ^~
m.mbs:5:25: note: 'cr' was first declared here
    5 | limit g1 in [-1, 1] as (cr, t)
      |                         ^~
""",
        id='generated_name_clash_explicit'),
    pytest.param(
        H + 'var z\neq x = y\n',
        """\
m.mbs:5:1: error: unexpected 'eq'; the statement before it is incomplete: expected 'in'
    5 | eq x = y
      | ^~
""",
        id='var_without_range'),
    pytest.param(
        H + 'var z in [3]\neq x = y\n',
        """\
m.mbs:4:12: error: unexpected ']'; expected ','
    4 | var z in [3]
      |            ^
""",
        id='range_one_bound'),
    pytest.param(
        H + 'eq x = (y))\n',
        """\
m.mbs:4:11: error: unmatched ')': no '(' is open before it
    4 | eq x = (y))
      |           ^
""",
        id='extra_rparen'),
    pytest.param(
        H + 'var z in [0, 1]]\neq x = z\n',
        """\
m.mbs:4:16: error: unmatched ']': no '[' is open before it
    4 | var z in [0, 1]]
      |                ^
""",
        id='extra_rbracket'),
    pytest.param(
        H + 'eq x = (y]\n',
        """\
m.mbs:4:10: error: missing ')' to close the '(' at line 4, column 8
    4 | eq x = (y]
      |          ^
m.mbs:4:8: note: the '(' is here
    4 | eq x = (y]
      |        ^
""",
        id='wrong_closer'),
    pytest.param(
        H + 'eq x y\n',
        """\
m.mbs:4:6: error: unexpected 'y'; expected an operator, '(', '.' or '='
    4 | eq x y
      |      ^
""",
        id='eq_no_equal'),
    pytest.param(
        H + 'eq x = y +\n',
        """\
m.mbs:4:11: error: unexpected end of file after '+'; expected an expression
    4 | eq x = y +
      |           ^
""",
        id='trailing_op'),
    pytest.param(
        H + 'eq x = y +\noutput x\n',
        """\
m.mbs:5:1: error: unexpected 'output'; the statement before it is incomplete: expected an expression
    5 | output x
      | ^~~~~~
""",
        id='trailing_op_next'),
    pytest.param(
        H + 'eq x = y\nlimit L: in [0, 1]\n',
        """\
m.mbs:5:10: error: unexpected 'in': an expression is missing before it
    5 | limit L: in [0, 1]
      |          ^~
""",
        id='label_without_limit'),
    pytest.param(
        H + 'eq x =\xa0y\n',
        'm.mbs:4:7: error: unexpected character U+00A0 (a non-breaking space); use a plain space\n    4 | eq x =\xa0y\n      |       ^\n',
        id='nbsp'),

]


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.mark.parametrize("source, expected", CASES)
def test_error_message(source, expected, mbslc, in_tmp):
    Path("m.mbs").write_text(source, encoding="utf-8")
    code, out, err = mbslc("m.mbs")
    assert (code, out) == (1, "")
    assert err == expected
    assert "Traceback" not in err


def test_error_through_check_command(mbslc, in_tmp):
    Path("m.mbs").write_text(H + "eq x = l1 + z\n", encoding="utf-8")
    code, out, err = mbslc("check", "m.mbs")
    assert (code, out) == (1, "")
    assert err == """\
m.mbs:4:13: error: undeclared name 'z'
    4 | eq x = l1 + z
      |             ^
"""


def test_not_utf8(mbslc, in_tmp):
    Path("m.mbs").write_bytes(b"var x in [0, 1]\neq x = 1 # \xc3\xa9t\xe9\n")
    code, out, err = mbslc("m.mbs")
    assert (code, out) == (1, "")
    # the column counts characters (the 'é' before the bad byte is one)
    assert err == """\
m.mbs:2:14: error: the file is not UTF-8 text (byte 0xe9 at offset 30)
    2 | eq x = 1 # \u00e9t\ufffd
      |              ^
"""


def test_tab_before_culprit(mbslc, in_tmp):
    Path("m.mbs").write_text("var x in [0, 1]\neq\tx = z\n", encoding="utf-8")
    code, _, err = mbslc("m.mbs")
    assert code == 1
    assert err == """\
m.mbs:2:8: error: undeclared name 'z'
    2 | eq x = z
      |        ^
"""


def test_multiline_statement_error_points_at_its_line(mbslc, in_tmp):
    Path("m.mbs").write_text("var x in [0, 1]\neq x =\n   1 + q\n", encoding="utf-8")
    code, _, err = mbslc("m.mbs")
    assert code == 1
    assert err == """\
m.mbs:3:8: error: undeclared name 'q'
    3 |    1 + q
      |        ^
"""


# ------------------------------------------------------------- the CLI

def test_wrt_flag_names_unknown_variable(mbslc, in_tmp):
    Path("m.mbs").write_text(H + "eq x = y\n", encoding="utf-8")
    code, out, err = mbslc("m.mbs", "--wrt", "z")
    assert (code, out) == (1, "")
    assert err == "m.mbs: error: '--wrt' names 'z', which is not declared\n"


def test_wrt_flag_did_you_mean(mbslc, in_tmp):
    Path("m.mbs").write_text(H + "eq x = y\n", encoding="utf-8")
    code, out, err = mbslc("m.mbs", "--wrt", "xx")
    assert (code, out) == (1, "")
    assert err == "m.mbs: error: '--wrt' names 'xx', which is not declared; did you mean 'x'?\n"


def test_unknown_flag_is_a_usage_error(mbslc, in_tmp):
    Path("m.mbs").write_text(H + "eq x = y\n", encoding="utf-8")
    code, out, err = mbslc("m.mbs", "--bogus")
    assert (code, out) == (2, "")
    assert err.startswith("usage: mbslc ")
    assert err.endswith("mbslc: error: unrecognized arguments: --bogus\n")
    assert "Traceback" not in err


def test_unknown_flag_of_check(mbslc, in_tmp):
    code, out, err = mbslc("check", "--bogus", "m.mbs")
    assert (code, out) == (2, "")
    assert err.startswith("usage: mbslc check ")
    assert err.endswith("mbslc check: error: unrecognized arguments: --bogus\n")


def test_missing_file_is_a_usage_error(mbslc, in_tmp):
    code, out, err = mbslc("nope.mbs")
    assert (code, out) == (2, "")
    assert err.startswith("usage: mbslc ")
    assert err.endswith("mbslc: error: cannot read 'nope.mbs': no such file\n")


def test_directory_is_a_usage_error(mbslc, in_tmp):
    os.mkdir("d.mbs")
    code, out, err = mbslc("d.mbs")
    assert (code, out) == (2, "")
    assert err.endswith("mbslc: error: cannot read 'd.mbs': not a file\n")


def test_no_file_at_all(mbslc, in_tmp):
    code, out, err = mbslc()
    assert (code, out) == (2, "")
    assert "the following arguments are required: FILE" in err


# ------------------------------------------- bad input leaves files alone

BAD_INPUTS = {
    "syntax": H + "eq x = (y\n",
    "semantic": H + "eq x = z\n",
    "not_utf8": b"var x in [0, 1]\neq x = 1 \xff\n",
}


def _write(path: Path, content) -> None:
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")


@pytest.mark.parametrize("kind", sorted(BAD_INPUTS))
def test_bad_input_leaves_existing_output_untouched(kind, mbslc, in_tmp):
    _write(Path("m.mbs"), BAD_INPUTS[kind])
    before = b"% an earlier result\n\x00 byte for byte\n"
    Path("out.cuik").write_bytes(before)
    Path("out.param").write_bytes(before)
    listing = sorted(os.listdir("."))
    code, out, err = mbslc("m.mbs", "-o", "out.cuik", "--param")
    assert code == 1 and out == ""
    assert err.startswith("m.mbs:")
    assert Path("out.cuik").read_bytes() == before
    assert Path("out.param").read_bytes() == before
    assert sorted(os.listdir(".")) == listing  # no temporary file left behind


@pytest.mark.parametrize("kind", sorted(BAD_INPUTS))
def test_bad_input_creates_no_file(kind, mbslc, in_tmp):
    _write(Path("m.mbs"), BAD_INPUTS[kind])
    code, _, _ = mbslc("m.mbs", "-o", "new.cuik", "--param")
    assert code == 1
    assert sorted(os.listdir(".")) == ["m.mbs"]


def test_good_input_writes_the_file(mbslc, in_tmp):
    # the counterpart of the two tests above: the same command does write
    Path("m.mbs").write_text((EXAMPLES / "three_r.mbs").read_text(encoding="utf-8"),
                             encoding="utf-8")
    code, out, err = mbslc("m.mbs", "-o", "new.cuik", "--param")
    assert (code, out, err) == (0, "", "")
    assert sorted(os.listdir(".")) == ["m.mbs", "new.cuik", "new.param"]


@pytest.mark.parametrize("umask,mode", [(0o022, 0o644), (0o002, 0o664), (0o077, 0o600)])
def test_output_files_get_the_mode_the_umask_gives(umask, mode, mbslc, in_tmp):
    # written through a temporary file (mkstemp: 0600) and a rename, but with the mode
    # of a plain write, so that a colleague can read the .cuik on a shared machine
    previous = os.umask(umask)
    try:
        code, _, err = mbslc(str(EXAMPLES / "two_r.mbs"), "-o", "new.cuik", "--param")
        assert code == 0, err
        code, _, err = mbslc("trace", str(EXAMPLES / "slider_crank.mbs"), "--points", "20",
                             "--csv", "p.csv")
        assert code == 0, err
    finally:
        os.umask(previous)
    for name in ("new.cuik", "new.param", "p.csv"):
        assert stat.S_IMODE(os.stat(name).st_mode) == mode, name


def test_overwritten_output_keeps_its_mode(mbslc, in_tmp):
    Path("old.cuik").write_text("old\n")
    os.chmod("old.cuik", 0o640)
    code, _, err = mbslc(str(EXAMPLES / "two_r.mbs"), "-o", "old.cuik")
    assert code == 0, err
    assert Path("old.cuik").read_text() != "old\n"
    assert stat.S_IMODE(os.stat("old.cuik").st_mode) == 0o640


# -------------------------------------------------------------- warnings

WARNINGS = [
    pytest.param(
        "var x in [-1, 1], y in [-1, 1], w in [0, 1]\neq x^2 + y^2 = 1\nsingular wrt x\n",
        """\
m.mbs:1:33: warning: variable 'w' appears in no equation
    1 | var x in [-1, 1], y in [-1, 1], w in [0, 1]
      |                                 ^~~~~~~~~~~
""",
        id="variable_in_no_equation"),
    pytest.param(
        "var x in [-1, 1], y in [-1, 1]\nangle g\neq x^2 + y^2 = 1\nsingular wrt x\n",
        """\
m.mbs:2:7: warning: angle 'g' appears in no equation but its own circle
    2 | angle g
      |       ^
""",
        id="angle_only_in_its_circle"),
    pytest.param(
        "var x in [-1, 1], y in [-1, 1], z in [-1, 1]\neq x^2 = 1\neq y = z\nsingular wrt x\n",
        """\
m.mbs:4:1: warning: the singularity system is over-determined: expected dimension -1 \
(nu + ne' - ne - 1 = 1 + 1 - 2 - 1); generically it has no solution
    4 | singular wrt x
      | ^~~~~~~~~~~~~~
""",
        id="negative_dimension"),
    pytest.param(
        "var x in [-1, 1], y in [-1, 1], z in [-1, 1]\neq x + y + z = 0\neq x + y - z = 1\n"
        "singular wrt x, y\n",
        """\
m.mbs:4:1: warning: 2 variables of interest, minus 0 rows without z entry, exceed the \
mobility nq - ne = 1: the singularity set may be empty or degenerate
    4 | singular wrt x, y
      | ^~~~~~~~~~~~~~~~~
""",
        id="more_outputs_than_mobility"),
    pytest.param(
        "var x in [-1, 1], y in [-1, 1]\neq x = y\nsingular wrt x, y\n",
        """\
m.mbs:3:1: warning: no equation involves the non-interest variables: no rank condition is \
generated
    3 | singular wrt x, y
      | ^~~~~~~~~~~~~~~~~
""",
        id="no_rank_condition"),
]


@pytest.mark.parametrize("source, expected", WARNINGS)
def test_warning_and_compilation_succeeds(source, expected, mbslc, in_tmp):
    Path("m.mbs").write_text(source, encoding="utf-8")
    code, out, err = mbslc("m.mbs", "-o", "m.cuik")
    assert (code, out) == (0, "")
    assert err == expected
    assert Path("m.cuik").read_text(encoding="utf-8").strip()


@pytest.mark.parametrize("source, expected", WARNINGS[:2])
def test_warning_through_check(source, expected, mbslc, in_tmp):
    """check shows the compiler's warning, and then its own: the variable (the angle) in
    no equation is free on the singularity set, a curve where the count expects points."""
    Path("m.mbs").write_text(source, encoding="utf-8")
    code, out, err = mbslc("check", "m.mbs")
    assert code == 0
    assert "warnings: 2" in out
    assert "  the set's dimension observed: 1 at 60 of the 60 points (expected 0)\n" in out
    assert err.startswith(expected)
    rest = err[len(expected):]
    assert rest.count("warning:") == 1
    assert "warning: the expected and the observed dimensions disagree: the singularity " \
           "set should have dimension 0, but at 60 of the 60 points found it has dimension " \
           "1 (a curve, e.g. at x = " in rest
    if "w in [0, 1]" in source:  # the cause, where check can name it
        assert "z variable w appears in no equation of Phi with a multiplier: its rank " \
               "condition is 0 = 0, not written: one equation fewer than the count " \
               "assumes" in rest


@pytest.mark.parametrize("name", sorted(p.stem for p in EXAMPLES.glob("*.mbs")))
def test_examples_compile_without_diagnostics(name, mbslc):
    code, out, err = mbslc(str(EXAMPLES / f"{name}.mbs"))
    assert code == 0 and out
    assert err == ""  # no error, and no warning either


# ------------------------------------------------------- deep nesting

@pytest.mark.parametrize("expr", ["-" * 3000 + "x", "(x+" * 300 + "1" + ")" * 300,
                                  "(x*" * 1000 + "1" + ")" * 1000, "^".join(["1"] * 1000)])
def test_deeply_nested_expression_is_an_error_not_a_crash(expr, mbslc, in_tmp):
    Path("m.mbs").write_text(f"var x in [0, 1], y in [0, 1]\neq y =\n  {expr}\n",
                             encoding="utf-8")
    code, out, err = mbslc("m.mbs")
    assert (code, out) == (1, "")
    first, source, caret = err.splitlines()
    assert first == ("m.mbs:2:1: error: this statement is nested too deeply: more than 200 "
                     "levels of parentheses, signs, products or powers; split it")
    assert source == "    2 | eq y ="
    assert caret == "      | ^~~~~~"


def test_a_long_sum_compiles(mbslc, in_tmp):
    """A sum is flat: 3000 terms are not 3000 levels."""
    Path("m.mbs").write_text("var x in [0, 1], y in [0, 1]\neq y = " + "+".join(["x"] * 3000)
                             + "\n", encoding="utf-8")
    code, out, err = mbslc("m.mbs")
    assert (code, err) == (0, "")
    assert "-3000*x + y = 0;" in out


def test_limit_beyond_the_range_warns(mbslc, in_tmp):
    Path("m.mbs").write_text("var x in [-5, 5], y in [-1, 1]\neq y = x^2\nlimit x in [-10, 10]\n",
                             encoding="utf-8")
    code, out, err = mbslc("m.mbs")
    assert code == 0 and out
    assert err == (
        "m.mbs:3:12: warning: the limit [-10, 10] on 'x' reaches beyond its range [-5, 5]: "
        "only their intersection is searched\n"
        "    3 | limit x in [-10, 10]\n"
        "      |            ^~~~~~~~~\n"
        "m.mbs:1:5: note: the range of 'x' is given here\n"
        "    1 | var x in [-5, 5], y in [-1, 1]\n"
        "      |     ^~~~~~~~~~~~\n")


def test_output_name_that_does_not_fit_the_target_warns(mbslc, in_tmp):
    code, out, err = mbslc(str(EXAMPLES / "two_r.mbs"), "--target", "latex", "-o", "two_r.pdf")
    assert code == 0
    assert err == "warning: the latex target writes .tex text, but the output is named 'two_r.pdf'\n"
    assert Path("two_r.pdf").read_text(encoding="utf-8").startswith("%")
