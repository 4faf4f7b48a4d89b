// bns_export: evaluate a LORENE Bin_NS solution (resu.d written by Bin_star/coal) at a list
// of points and write the fields as raw float64.  Part of SPHINCS-py's optional LORENE
// bridge; GPL-2 (see COPYING), because it links LORENE (Gourgoulhon et al. 2001,
// PRD 63, 064029; Taniguchi & Gourgoulhon 2002, PRD 66, 104019).
//
// usage: bns_export RESU POINTS OUT
//   POINTS  int64 n, then x[n], y[n], z[n] as float64, in km (LORENE's coordinates)
//   OUT     writes OUT.txt (one "key value" per line: global figures, LORENE's units)
//           and OUT.bin (float64, NFIELD blocks of n values, in the order of FIELDS below)
// Everything LORENE prints while reading goes to /dev/null; errors: one line on stderr, exit 1.
#include <cstdio>
#include <cstdlib>
#include <cstdint>
#include <fstream>
#include <iostream>
#include <vector>
#include <unistd.h>
#include <fcntl.h>
#include "bin_ns.h"

using namespace Lorene;

int main(int argc, char** argv) {
    if (argc != 4) {
        std::cerr << "usage: bns_export RESU POINTS OUT" << std::endl;
        return 1;
    }
    FILE* fp = std::fopen(argv[2], "rb");
    if (!fp) { std::cerr << "cannot read " << argv[2] << std::endl; return 1; }
    int64_t n = 0;
    if (std::fread(&n, sizeof(n), 1, fp) != 1 || n < 1) {
        std::cerr << "bad point file " << argv[2] << std::endl; return 1;
    }
    std::vector<double> x(n), y(n), z(n);
    bool ok = std::fread(x.data(), sizeof(double), n, fp) == (size_t)n
           && std::fread(y.data(), sizeof(double), n, fp) == (size_t)n
           && std::fread(z.data(), sizeof(double), n, fp) == (size_t)n;
    std::fclose(fp);
    if (!ok) { std::cerr << "short point file " << argv[2] << std::endl; return 1; }

    // Silence LORENE: its constructor writes to std::cout (and some routines to stdout).
    std::cout.flush();
    std::fflush(stdout);
    int saved = dup(1);
    int devnull = open("/dev/null", O_WRONLY);
    dup2(devnull, 1);
    std::streambuf* old = std::cout.rdbuf();
    std::ofstream sink("/dev/null");
    std::cout.rdbuf(sink.rdbuf());
    Bin_NS bns((int)n, x.data(), y.data(), z.data(), argv[1]);
    std::cout.rdbuf(old);
    std::fflush(stdout);
    dup2(saved, 1);
    close(devnull);

    std::string out(argv[3]);
    std::ofstream txt((out + ".txt").c_str());
    txt.precision(17);
    txt << "eos_name1 " << '"' << bns.eos_name1 << '"' << "\n"
        << "gamma_poly1 " << bns.gamma_poly1 << "\n" << "kappa_poly1 " << bns.kappa_poly1 << "\n"
        << "eos_name2 " << '"' << bns.eos_name2 << '"' << "\n"
        << "gamma_poly2 " << bns.gamma_poly2 << "\n" << "kappa_poly2 " << bns.kappa_poly2 << "\n"
        << "omega " << bns.omega << "\n" << "dist " << bns.dist << "\n"
        << "dist_mass " << bns.dist_mass << "\n"
        << "mass1_b " << bns.mass1_b << "\n" << "mass2_b " << bns.mass2_b << "\n"
        << "mass_adm " << bns.mass_adm << "\n" << "angu_mom " << bns.angu_mom << "\n"
        << "rad1_x_comp " << bns.rad1_x_comp << "\n" << "rad1_y " << bns.rad1_y << "\n"
        << "rad1_z " << bns.rad1_z << "\n" << "rad1_x_opp " << bns.rad1_x_opp << "\n"
        << "rad2_x_comp " << bns.rad2_x_comp << "\n" << "rad2_y " << bns.rad2_y << "\n"
        << "rad2_z " << bns.rad2_z << "\n" << "rad2_x_opp " << bns.rad2_x_opp << "\n"
        << "npoints " << n << "\n";
    txt.close();

    // FIELDS: nnn beta_x beta_y beta_z g_xx g_xy g_xz g_yy g_yz g_zz
    //         k_xx k_xy k_xz k_yy k_yz k_zz nbar ener_spec u_euler_x u_euler_y u_euler_z
    const double* fields[] = {bns.nnn, bns.beta_x, bns.beta_y, bns.beta_z,
                              bns.g_xx, bns.g_xy, bns.g_xz, bns.g_yy, bns.g_yz, bns.g_zz,
                              bns.k_xx, bns.k_xy, bns.k_xz, bns.k_yy, bns.k_yz, bns.k_zz,
                              bns.nbar, bns.ener_spec,
                              bns.u_euler_x, bns.u_euler_y, bns.u_euler_z};
    FILE* fo = std::fopen((out + ".bin").c_str(), "wb");
    if (!fo) { std::cerr << "cannot write " << out << ".bin" << std::endl; return 1; }
    for (int f = 0; f < 21; f++) std::fwrite(fields[f], sizeof(double), n, fo);
    std::fclose(fo);
    return 0;
}
