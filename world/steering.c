/* An arena interval's steps in C (world/steering.py loads this, built by `make`): before each
 * of chipmunk's steps, every driven robot's wheels (its kinematic control body) get its forward
 * speed along the body's heading. The same chipmunk calls in the same order as steering.py's
 * Python loop, so the bodies move bit for bit alike; chipmunk's functions come in as pointers
 * (pymunk's own), so nothing here links against chipmunk. Built with -ffp-contract=off: each
 * product rounds as Python's does. */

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
