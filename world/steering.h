/* The C loops' declarations: steering.c includes them, and world/steering.py hands this same
 * text to cffi as its cdef (so no preprocessor lines here). */

typedef struct {
    double x, y;
} vect;

typedef vect (*rotation_fn)(const void *body);
typedef void (*velocity_fn)(void *body, vect velocity);
typedef void (*step_fn)(void *space, double dt);
typedef vect (*position_fn)(const void *body);
typedef double (*angle_fn)(const void *body);

void talkbots_steer_and_step(void *space, step_fn step, rotation_fn rotation_of,
                             velocity_fn set_velocity, void *const *bodies,
                             void *const *controls, const double *forward, int driven, int steps,
                             double dt);

void talkbots_read_poses(position_fn position_of, angle_fn angle_of, void *const *bodies,
                         int count, int decimals, double *poses, double *rounded);
double talkbots_round_decimals(double value, int decimals);
