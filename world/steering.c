/* An arena interval's steps in C (world/steering.py loads this, built by `make`): before each
 * of chipmunk's steps, every driven robot's wheels (its kinematic control body) get its forward
 * speed along the body's heading. The same chipmunk calls in the same order as steering.py's
 * Python loop, so the bodies move bit for bit alike; chipmunk's functions come in as pointers
 * (pymunk's own), so nothing here links against chipmunk. Built with -ffp-contract=off: each
 * product rounds as Python's does. */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "steering.h"

void talkbots_steer_and_step(void *space, step_fn step, rotation_fn rotation_of,
                             velocity_fn set_velocity, void *const *bodies,
                             void *const *controls, const double *forward, int driven, int steps,
                             double dt)
{
    for (int s = 0; s < steps; s++) {
        for (int i = 0; i < driven; i++) {
            vect rotation = rotation_of(bodies[i]);
            vect velocity = {rotation.x * forward[i], rotation.y * forward[i]};
            set_velocity(controls[i], velocity);
        }
        step(space, dt);
    }
}

/* `value` rounded to `decimals` (0 to 22) decimals exactly as Python's round(value, decimals)
 * rounds it: to the nearest, ties to even, of the value's exact binary expansion. The product
 * by the scale (10^decimals, a double itself) rounds once; fma gives what that rounding lost,
 * exactly, and that can only matter where the rounded product lies on a half itself (below
 * 2^52 a half is a double, so a product on one side of it cannot round to the other side).
 * The quotient by the scale is then the double nearest the decimal, as Python's parsing of it
 * is. Beyond 2^52 (no pose comes near) the decimal is printed and parsed, as Python does. */
double talkbots_round_decimals(double value, int decimals)
{
    if (!isfinite(value) || decimals < 0 || decimals > 22)
        return value;
    double scale = 1.0;
    for (int i = 0; i < decimals; i++)
        scale *= 10.0; /* exact up to 10^22 */
    double product = value * scale;
    if (!(fabs(product) < 0x1p52)) {
        char text[400]; /* the longest double printed whole, and 22 decimals */
        snprintf(text, sizeof text, "%.*f", decimals, value);
        return strtod(text, NULL);
    }
    double lost = fma(value, scale, -product);
    double whole = nearbyint(product); /* ties to even */
    double past = product - whole;     /* exact: within a half of a whole number */
    if (past == 0.5 && lost > 0)
        whole += 1;
    else if (past == -0.5 && lost < 0)
        whole -= 1;
    return whole / scale;
}

/* Every body's pose (x, y, angle) into poses[3 * i ...], and rounded to `decimals` into
 * rounded[3 * i ...]: what the log and the dashboards are sent. */
void talkbots_read_poses(position_fn position_of, angle_fn angle_of, void *const *bodies,
                         int count, int decimals, double *poses, double *rounded)
{
    for (int i = 0; i < count; i++) {
        vect position = position_of(bodies[i]);
        double *pose = poses + 3 * i;
        pose[0] = position.x;
        pose[1] = position.y;
        pose[2] = angle_of(bodies[i]);
        for (int k = 0; k < 3; k++)
            rounded[3 * i + k] = talkbots_round_decimals(pose[k], decimals);
    }
}
