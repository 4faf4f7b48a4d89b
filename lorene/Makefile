# Builds the LORENE bridge of SPHINCS-py (GPL-2, see COPYING) against an installed LORENE:
#   build/init_bin, build/coal   LORENE's Bin_star driver, compiled unchanged from its sources
#   build/bns_export             evaluates a resu.d at given points (bns_export.C)
# Debian/Ubuntu: apt-get install liblorene-dev lorene-codes-src liblorene-export-debian0 \
#                                gfortran g++ make
HOME_LORENE ?= /usr/lib/x86_64-linux-gnu/lorene
CODES       ?= /usr/share/lorene/Codes/Bin_star
BUILD       ?= build
CXX         ?= g++
CXXFLAGS    ?= -O2
INC   = -I$(HOME_LORENE)/C++/Include -Iinclude
LIBS  = -L$(HOME_LORENE)/Lib -llorene -llorenef77 -llapack -lblas -lgsl -lgslcblas -lfftw3 \
        -lgfortran -lm
PGPLOT = -lcpgplot -lpgplot -lX11

.PHONY: all clean header
all: $(BUILD)/init_bin $(BUILD)/coal $(BUILD)/bns_export

$(BUILD):
	@mkdir -p $(BUILD)

$(BUILD)/%.C: $(CODES)/%.C | $(BUILD)
	@cp $< $@

$(BUILD)/init_bin $(BUILD)/coal: $(BUILD)/%: $(BUILD)/%.C
	$(CXX) $(CXXFLAGS) -w $(INC) -o $@ $< $(LIBS) $(PGPLOT)

$(BUILD)/bns_export: bns_export.C include/bin_ns.h | $(BUILD)
	$(CXX) $(CXXFLAGS) $(INC) -o $@ $< -L$(HOME_LORENE)/Lib -llorene_export $(LIBS)

# include/bin_ns.h is LORENE's own header (Export/C++/Include), not shipped by Debian's
# binary packages; it came from the source package of the same version:
#   echo 'deb-src http://deb.debian.org/debian bookworm main' > /etc/apt/sources.list.d/src.list
#   apt-get update && apt-get source lorene
header:
	@echo "include/bin_ns.h: from lorene_0.0.0~cvs20161116+dfsg.orig.tar.xz, Export/C++/Include"

clean:
	rm -rf $(BUILD)
