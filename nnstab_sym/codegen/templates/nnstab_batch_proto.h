/* One RK4 step of the @{law} loop for n robots at one time t: x, p, x_next of n robots (stride ld);
 * x_next must not overlap x.  Robot r equals nnstab_step(NNSTAB_@{law}, ...) on robot r alone. */
int nnstab_batch_step_@{law}(long n, const double *x, double t, double dt, const double *p, long ld,
                             double *x_next);

/* n_logs * log_every RK4 steps of the @{law} loop for n robots from t = 0, without storing the
 * trajectory: metrics (NNSTAB_NM rows of ld) as listed above, and the final states (x_final, may
 * be NULL).  eps is the radius of the ball (eps = 0: never inside). */
int nnstab_batch_simulate_@{law}(long n, const double *x0, const double *p, long ld, double dt, long n_logs,
                                 long log_every, double eps, double *metrics, double *x_final);
